#version 450 core
// The Warp engine's shaders (kernels/shaders/) in GLSL: unlit, lambert and standard (Unity
// Standard, metallic setup: GGX / height-correlated Smith / Schlick, Lambert diffuse, ambient
// with Unity's ambient specular), tangent-space normal maps (kernels/gbuffer.py), occlusion on
// the indirect term, emissive, image-based lighting from the Warp engine's own tables
// (kernels/environment.py), then exposure, the tone curve and the LDR clamp.
#define MAX_LIGHTS 8
#define MAX_ENV_LEVELS 8
const float PI = 3.14159265358979;
const float INV_PI = 0.318309886183791;
const float INV_TWO_PI = 0.159154943091895;
const float MIN_ROUGHNESS = 0.045;
const float DIELECTRIC_F0 = 0.04;

in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_tangent;
flat in float v_has_uv;
flat in int v_view;

uniform sampler2D base_color_map;  // linear rgb (sRGB decoded at load, as the Warp engine's)
uniform sampler2D roughness_map;   // r
uniform sampler2D metallic_map;    // r
uniform sampler2D emissive_map;    // linear rgb (white without a map: the factor alone)
uniform sampler2D normal_map;      // tangent-space normal stored 0..1
uniform sampler2D occlusion_map;   // r (white without a map: 1)
uniform int has_normal_map;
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
uniform int env_levels;            // 0: no environment
uniform vec3 env_sh[9];            // SH9 of irradiance / pi, intensity included
uniform sampler2D env_radiance;    // the prefiltered levels stacked (opengl/environment.py)
uniform ivec3 env_level[MAX_ENV_LEVELS];  // (first row, width, height) of each level
uniform sampler2D env_brdf;        // split sum (A, B): row = roughness, column = n.v
uniform int env_brdf_size;
uniform float exposure;
uniform int tonemap;               // 0 none, 1 ACES (Narkowicz)
uniform int ldr;                   // 1: clamp to [0, 1] like an 8-bit render target

out vec4 frag;

float pow5(float x) { float x2 = x * x; return x2 * x2 * x; }

// --- image-based lighting: kernels/environment.py, line for line ---------------------------
vec3 sh9_irradiance(vec3 n) {
    float x = n.x, y = n.y, z = n.z;
    vec3 e = env_sh[0] * 0.282095;
    e += env_sh[1] * (0.488603 * y) + env_sh[2] * (0.488603 * z) + env_sh[3] * (0.488603 * x);
    e += env_sh[4] * (1.092548 * x * y) + env_sh[5] * (1.092548 * y * z) + env_sh[6] * (0.315392 * (3.0 * z * z - 1.0));
    e += env_sh[7] * (1.092548 * x * z) + env_sh[8] * (0.546274 * (x * x - y * y));
    return max(e, vec3(0.0));
}

vec2 equirect_uv(vec3 d) {
    // GLSL's atan(y, x) is undefined at (0, 0), Warp's atan2 gives 0: only straight up / down
    float azimuth = (d.x == 0.0 && d.z == 0.0) ? 0.0 : atan(d.x, -d.z);
    return vec2(0.5 + azimuth * INV_TWO_PI, acos(clamp(d.y, -1.0, 1.0)) * INV_PI);
}

vec3 env_texel(int level, int x, int y) {
    return texelFetch(env_radiance, ivec2(x, env_level[level].x + y), 0).rgb;
}

// Bilinear, u wraps, v clamps at the poles; the Warp kernel's weights, not the driver's filter.
vec3 sample_equirect(int level, vec2 uv) {
    int w = env_level[level].y;
    int h = env_level[level].z;
    float sx = (uv.x - floor(uv.x)) * float(w) - 0.5;
    float sy = clamp(uv.y * float(h) - 0.5, 0.0, float(h - 1));
    float fx = floor(sx);
    float fy = floor(sy);
    float tx = sx - fx;
    float ty = sy - fy;
    int x0 = int(fx);
    if (x0 < 0) x0 += w;
    int x1 = x0 + 1;
    if (x1 >= w) x1 -= w;
    int y0 = int(fy);
    int y1 = min(y0 + 1, h - 1);
    vec3 top = mix(env_texel(level, x0, y0), env_texel(level, x1, y0), tx);
    vec3 bottom = mix(env_texel(level, x0, y1), env_texel(level, x1, y1), tx);
    return mix(top, bottom, ty);
}

vec3 prefiltered_radiance(vec3 d, float perceptual_roughness) {
    float lod = clamp(perceptual_roughness, 0.0, 1.0) * float(env_levels - 1);
    int l0 = int(floor(lod));
    float t = lod - float(l0);
    vec2 uv = equirect_uv(d);
    vec3 c0 = sample_equirect(l0, uv);
    if (t > 0.0) return mix(c0, sample_equirect(min(l0 + 1, env_levels - 1), uv), t);
    return c0;
}

vec2 split_sum_brdf(float nv, float perceptual_roughness) {
    int s = env_brdf_size;
    float last = float(s - 1);
    float fx = clamp(nv, 0.0, 1.0) * last;
    float fy = clamp(perceptual_roughness, 0.0, 1.0) * last;
    int x0 = min(int(fx), s - 2);
    int y0 = min(int(fy), s - 2);
    float tx = fx - float(x0);
    float ty = fy - float(y0);
    vec2 top = mix(texelFetch(env_brdf, ivec2(x0, y0), 0).rg, texelFetch(env_brdf, ivec2(x0 + 1, y0), 0).rg, tx);
    vec2 bottom = mix(texelFetch(env_brdf, ivec2(x0, y0 + 1), 0).rg,
                      texelFetch(env_brdf, ivec2(x0 + 1, y0 + 1), 0).rg, tx);
    return mix(top, bottom, ty);
}

vec3 environment_lighting(vec3 n, vec3 view_dir, vec3 diffuse_albedo, vec3 f0, float perceptual_roughness) {
    if (env_levels == 0) return vec3(0.0);
    float nv = max(dot(n, view_dir), 1.0e-4);
    vec3 r = n * (2.0 * dot(n, view_dir)) - view_dir;
    vec2 ab = split_sum_brdf(nv, perceptual_roughness);
    vec3 spec = prefiltered_radiance(normalize(r), perceptual_roughness);
    return diffuse_albedo * sh9_irradiance(n) + spec * (f0 * ab.x + vec3(ab.y));
}

// --- the standard shader's lighting: kernels/shaders/standard.py's pbr_lighting -------------
vec3 pbr_lighting(vec3 n, vec3 view_dir, vec3 diffuse_albedo, vec3 f0, float perceptual_roughness,
                  float reflectivity, float occlusion) {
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
    vec3 indirect = ambient * (diffuse_albedo + ambient_spec);
    // the unclamped roughness, as the Warp shader passes it (the lookups clamp to [0, 1])
    indirect += environment_lighting(n, view_dir, diffuse_albedo, f0, perceptual_roughness);
    return color + indirect * occlusion;
}

vec3 aces(vec3 x) {
    x = max(x, vec3(0.0));
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

// The G-buffer's normal-mapped normal (kernels/gbuffer.py: build_gbuffer's frame, perturb_normal):
// T Gram-Schmidt against the camera-facing N, B = cross(N, T) * w, the whole frame flipped with
// N on a back face (so w flips too); no uvs, no tangent or a degenerate one leaves n as is.
vec3 normal_mapped(vec3 n, bool flipped) {
    if (has_normal_map == 0 || v_has_uv < 0.5) return n;
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    float w = v_tangent.w > 1.0e-6 ? 1.0 : (v_tangent.w < -1.0e-6 ? -1.0 : 0.0);
    if (w == 0.0 || length(t) <= 1.0e-12) return n;
    t = normalize(t);
    if (flipped) w = -w;
    vec3 texel = texture(normal_map, v_uv).rgb;
    vec3 b = cross(n, t) * w;
    vec3 m = t * (2.0 * texel.x - 1.0) + b * (2.0 * texel.y - 1.0) + n * (2.0 * texel.z - 1.0);
    float len = length(m);
    return len > 1.0e-8 ? m / len : n;
}

void main() {
    // Trilinear samples through the hardware sampler (driver-built mips, repeat addressing).
    vec3 base = texture(base_color_map, v_uv).rgb * base_color_factor.rgb;
    float roughness = texture(roughness_map, v_uv).r * roughness_factor;
    float metallic = texture(metallic_map, v_uv).r * metallic_factor;
    vec3 emissive = texture(emissive_map, v_uv).rgb * emissive_factor;
    float occlusion = texture(occlusion_map, v_uv).r;

    vec3 n = v_normal;
    if (dot(n, n) > 0.0) {
        n = normalize(n);
    } else {  // opposite corner normals cancelled: the geometric normal
        n = normalize(cross(dFdx(v_position), dFdy(v_position)));
    }
    vec3 view_dir = normalize(camera_centers[v_view] - v_position);
    bool flipped = dot(n, view_dir) < 0.0;
    if (flipped) n = -n;  // two-sided, as the Warp G-buffer
    n = normal_mapped(n, flipped);

    vec3 rgb;
    if (shader == 0) {
        rgb = base + emissive;
    } else if (shader == 1) {
        vec3 irradiance = ambient;
        if (env_levels > 0) irradiance += sh9_irradiance(n);
        irradiance *= occlusion;
        for (int i = 0; i < light_count; ++i) irradiance += light_colors[i] * max(dot(n, light_directions[i]), 0.0);
        rgb = base * irradiance + emissive;
    } else {
        float m = clamp(metallic, 0.0, 1.0);
        vec3 f0 = vec3(DIELECTRIC_F0) + (base - vec3(DIELECTRIC_F0)) * m;
        float reflectivity = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * m;
        rgb = pbr_lighting(n, view_dir, base * (1.0 - m), f0, roughness, reflectivity, occlusion) + emissive;
    }
    if (exposure != 0.0) rgb *= exp2(exposure);
    if (tonemap == 1) rgb = aces(rgb);
    if (ldr == 1) rgb = clamp(rgb, 0.0, 1.0);
    frag = vec4(rgb, 1.0);
}
