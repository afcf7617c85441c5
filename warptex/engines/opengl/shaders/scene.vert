#version 450 core
// All views of a pass in one instanced draw: instance i is view i, drawn into its tile of one
// large framebuffer. Each camera's clip matrix has y flipped, so that window y is the image row
// (row 0 at the top, as Cameras.project); the clip distances cut every view at its own frustum
// sides, which is what a viewport of the tile's size would do.
#define MAX_VIEWS 64
uniform mat4 world_to_camera[MAX_VIEWS];
uniform mat4 projection[MAX_VIEWS];
uniform vec4 tile[MAX_VIEWS];  // NDC of the whole framebuffer = ndc * tile.xy + tile.zw

in vec3 in_position;  // world
in vec3 in_normal;    // world, per corner
in vec2 in_uv;        // glTF convention (v down): the texture's first row is t = 0
in float in_has_uv;   // 1 where the triangle has uvs
in vec4 in_tangent;   // world tangent + bitangent sign w (0: no frame), per corner (warptex.tangents)

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_tangent;
flat out float v_has_uv;
flat out int v_view;
out float gl_ClipDistance[4];

void main() {
    int i = gl_InstanceID;
    v_position = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    v_tangent = in_tangent;
    v_has_uv = in_has_uv;
    v_view = i;
    vec4 clip = projection[i] * (world_to_camera[i] * vec4(in_position, 1.0));
    gl_ClipDistance[0] = clip.w + clip.x;
    gl_ClipDistance[1] = clip.w - clip.x;
    gl_ClipDistance[2] = clip.w + clip.y;
    gl_ClipDistance[3] = clip.w - clip.y;
    clip.xy = clip.xy * tile[i].xy + tile[i].zw * clip.w;
    gl_Position = clip;
}
