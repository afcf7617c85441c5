#version 450 core
// The engine's own footprint (the uv map of Algorithm 1): per pixel the uv, its screen
// derivatives, the material and the level of detail the hardware sampler picks for each map
// (textureQueryLod on the very samplers the shading pass uses, with the same uv interpolant,
// hence the same derivatives and the same LOD formula, bias and clamping as its texture()).
in vec3 v_position;
in vec3 v_normal;
in vec2 v_uv;
flat in float v_has_uv;

uniform sampler2D base_color_map;
uniform sampler2D roughness_map;
uniform sampler2D metallic_map;
uniform sampler2D emissive_map;
uniform int material;

layout(location = 0) out vec4 o_uv;     // (u, v, material or -1 without uvs, coverage 1)
layout(location = 1) out vec4 o_deriv;  // (d uv / d x, d uv / d y), image axes (y down)
layout(location = 2) out vec4 o_lod;    // level of detail of base colour, roughness, metallic, emissive

void main() {
    bool textured = v_has_uv > 0.5;
    o_uv = vec4(v_uv, textured ? float(material) : -1.0, 1.0);
    o_deriv = vec4(dFdxFine(v_uv), dFdyFine(v_uv));
    o_lod = vec4(textureQueryLod(base_color_map, v_uv).x, textureQueryLod(roughness_map, v_uv).x,
                 textureQueryLod(metallic_map, v_uv).x, textureQueryLod(emissive_map, v_uv).x);
}
