#version 450 core
// One camera of the batch: world -> camera (OpenGL axes) and the camera's clip matrix with y
// flipped, so that window y is the image row (row 0 at the top, as Cameras.project).
uniform mat4 world_to_camera;
uniform mat4 projection;

in vec3 in_position;  // world
in vec3 in_normal;    // world, per corner
in vec2 in_uv;        // glTF convention (v down): the texture's first row is t = 0
in float in_has_uv;   // 1 where the triangle has uvs

out vec3 v_position;
out vec3 v_normal;
out vec2 v_uv;
flat out float v_has_uv;

void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_uv = in_uv;
    v_has_uv = in_has_uv;
    gl_Position = projection * (world_to_camera * vec4(in_position, 1.0));
}
