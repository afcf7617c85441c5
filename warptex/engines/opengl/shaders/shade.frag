#version 450 core
// The Warp engine's shaders (kernels/shaders/) in GLSL: unlit, lambert and standard (Unity
// Standard, metallic setup: GGX / height-correlated Smith / Schlick, Lambert diffuse, ambient
// with Unity's ambient specular), then exposure, the tone curve and the LDR clamp.
#define MAX_LIGHTS 8
const float PI = 3.14159265358979;
const float MIN_ROUGHNESS = 0.045;
const float DIELECTRIC_F0 = 0.04;

in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
flat in float v_has_uv;
flat in int v_view;

uniform sampler2D base_color_map;  // linear rgb (sRGB decoded at load, as the Warp engine's)
uniform sampler2D roughness_map;   // r
uniform sampler2D metallic_map;    // r
uniform vec4 base_color_factor;
uniform float metallic_factor;
uniform float roughness_factor;
uniform vec3 emissive_factor;
uniform vec3 camera_centers[64];  // per view of the pass (scene.vert's MAX_VIEWS)
uniform int shader;                // 0 unlit, 1 lambert, 2 standard
uniform int light_count;
uniform vec3 light_directions[MAX_LIGHTS];  // towards each light
uniform vec3 light_colors[MAX_LIGHTS];
uniform vec3 ambient;
uniform float exposure;
uniform int tonemap;               // 0 none, 1 ACES (Narkowicz)
uniform int ldr;                   // 1: clamp to [0, 1] like an 8-bit render target

out vec4 frag;

float pow5(float x) { float x2 = x * x; return x2 * x2 * x; }

vec3 pbr_lighting(vec3 n, vec3 view_dir, vec3 diffuse_albedo, vec3 f0, float perceptual_roughness,
                  float reflectivity) {
    float nv = max(dot(n, view_dir), 1.0e-4);
    float pr = clamp(perceptual_roughness, MIN_ROUGHNESS, 1.0);
    float a = pr * pr;
    float a2 = a * a;
    vec3 color = vec3(0.0);
    for (int i = 0; i < light_count; ++i) {
        vec3 l = light_directions[i];
        float nl = dot(n, l);
        if (nl > 0.0) {
            vec3 h = normalize(l + view_dir);
            float nh = max(dot(n, h), 0.0);
            float lh = max(dot(l, h), 0.0);
            float d = nh * nh * (a2 - 1.0) + 1.0;
            float ndf = a2 / (PI * d * d);
            float vis = 0.5 / (nl * sqrt(nv * nv * (1.0 - a2) + a2) + nv * sqrt(nl * nl * (1.0 - a2) + a2));
            vec3 fresnel = f0 + (vec3(1.0) - f0) * pow5(1.0 - lh);
            color += light_colors[i] * (diffuse_albedo + fresnel * (PI * ndf * vis)) * nl;
        }
    }
    float grazing = clamp(1.0 - pr + reflectivity, 0.0, 1.0);
    vec3 ambient_spec = (f0 + (vec3(grazing) - f0) * pow5(1.0 - nv)) / (a2 + 1.0);
    return color + ambient * (diffuse_albedo + ambient_spec);
}

vec3 aces(vec3 x) {
    x = max(x, vec3(0.0));
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

void main() {
    // Trilinear samples through the hardware sampler (driver-built mips, repeat addressing).
    vec3 base = texture(base_color_map, v_uv).rgb * base_color_factor.rgb;
    float roughness = texture(roughness_map, v_uv).r * roughness_factor;
    float metallic = texture(metallic_map, v_uv).r * metallic_factor;

    vec3 n = v_normal;
    if (dot(n, n) > 0.0) {
        n = normalize(n);
    } else {  // opposite corner normals cancelled: the geometric normal
        n = normalize(cross(dFdx(v_position), dFdy(v_position)));
    }
    vec3 view_dir = normalize(camera_centers[v_view] - v_position);
    if (dot(n, view_dir) < 0.0) n = -n;  // two-sided, as the Warp G-buffer

    vec3 rgb;
    if (shader == 0) {
        rgb = base + emissive_factor;
    } else if (shader == 1) {
        vec3 irradiance = ambient;
        for (int i = 0; i < light_count; ++i) irradiance += light_colors[i] * max(dot(n, light_directions[i]), 0.0);
        rgb = base * irradiance;
    } else {
        float m = clamp(metallic, 0.0, 1.0);
        vec3 f0 = vec3(DIELECTRIC_F0) + (base - vec3(DIELECTRIC_F0)) * m;
        float reflectivity = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * m;
        rgb = pbr_lighting(n, view_dir, base * (1.0 - m), f0, roughness, reflectivity) + emissive_factor;
    }
    if (exposure != 0.0) rgb *= exp2(exposure);
    if (tonemap == 1) rgb = aces(rgb);
    if (ldr == 1) rgb = clamp(rgb, 0.0, 1.0);
    frag = vec4(rgb, 1.0);
}
