"""Deferred shading of a G-buffer with a pluggable black-box shader `@wp.func`: the structs a shader
sees and the kernel factory `make_shade_kernel` (docs/architecture.md, "Texture sampling and shading").
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

from .environment import Environment  # noqa: E402
from .post import post_process  # noqa: E402
from .sampling import TextureSet, sample_material_maps, sample_trilinear  # noqa: E402


@wp.struct
class SurfaceSample:
    """World-space shading point: position, unit normal facing the viewer (normal-mapped in the
    G-buffer where the material has a normal map), glTF uv."""

    position: wp.vec3
    normal: wp.vec3
    uv: wp.vec2


@wp.struct
class MaterialSample:
    """Material values at the shading point (texture * factor, glTF rules); colors linear."""

    base_color: wp.vec3
    alpha: float
    metallic: float
    roughness: float  # perceptual roughness (glTF); shaders clamp it away from 0
    emissive: wp.vec3  # emissive map * emissive factor (the factor alone without a map)
    occlusion: float  # occlusion map (R), 1.0 without one; shaders multiply the ambient / indirect term by it


@wp.struct
class LightRig:
    """Directional lights + uniform ambient + an optional environment (image-based lighting).
    directions: [>= count] unit vec3 TOWARDS each light; colors: [>= count] linear vec3
    (intensity included); ambient: linear vec3; environment: kernels.environment.Environment
    (levels 0 = none)."""

    directions: wp.array(dtype=wp.vec3)
    colors: wp.array(dtype=wp.vec3)
    count: int
    ambient: wp.vec3
    environment: Environment


SHADER_NAMES = ("unlit", "lambert", "standard", "specular", "toon")


def shader_by_name(name):
    """The built-in shader `@wp.func` called `name` (one of SHADER_NAMES); a `wp.Function`
    passes through unchanged, so callers can hand in a custom shader wherever a name is accepted."""
    if isinstance(name, wp.Function):
        return name
    # Imported here: the shader modules import this module's structs.
    from .shaders import lambert, specular, standard, toon, unlit

    table = {
        "unlit": unlit.unlit,
        "lambert": lambert.lambert,
        "standard": standard.standard,
        "specular": specular.specular,
        "toon": toon.toon,
    }
    if name not in table:
        raise ValueError(f"unknown shader {name!r}; built-in shaders: {', '.join(SHADER_NAMES)}")
    return table[name]


_SHADE_KERNELS = {}
DEFAULT_LAUNCH_BOUNDS = (256, 4)
"""The engine's register budget for shading kernels: 4 blocks of 256 threads per SM. The
standard shader is latency-bound (dependent G-buffer, table and texel loads), so occupancy beats
spill-free code: one render of 36 x 1024^2 took 2.56 ms unbounded (94 registers on sm_90), 2.07 ms
under (256, 3) (80, no spills), 1.82 ms under (256, 4) (64, 64 B spilled), 1.83 under (128, 6)
and 1.88 at 72 registers (examples/render_cost.py, one H100 80GB HBM3)."""


def make_shade_kernel(shader_func, launch_bounds=None, max_registers=None):
    """Kernel shading every pixel of a G-buffer with `shader_func` (cached per shader function
    and register setting).

    launch_bounds / max_registers: CUDA register budget of the kernel (Warp's kernel options;
    the engine uses DEFAULT_LAUNCH_BOUNDS).

    `shader_func(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig,
    material: MaterialSample) -> wp.vec3` returns linear rgb; view_dir is the unit vector from the
    surface to the camera centre. Launch with dim = V*H*W and inputs, in this order:

        material: wp.array(int32)  [V*H*W]  material id, -1 = background (writes vec4(0))
        position: wp.array(vec3)   [V*H*W]  world
        normal: wp.array(vec3)     [V*H*W]  world, facing the camera, normal-mapped by the
                                            G-buffer pass (kernels.gbuffer.apply_normal_map);
                                            renormalized here
        uv, uv_dx, uv_dy: wp.array(vec2) [V*H*W]  glTF uv and its d/d pixel x, y
        camera_centers: wp.array(vec3) [V]  world camera centres
        height: int, width: int             image size (p = (v*height + y)*width + x)
        base_color_map, roughness_map, metallic_map: TextureSet  (channels 3, 1, 1)
        occlusion_map, emissive_map: TextureSet  (channels 1, 3; sampled only for materials
                                            that have them: no map costs no texel work)
        base_color_factor: wp.array(vec4)  [M]  linear RGBA
        metallic_factor: wp.array(float)   [M]
        roughness_factor: wp.array(float)  [M]
        emissive_factor: wp.array(vec3)    [M]
        lights: LightRig
        exposure: float                     EV stops (rgb * 2^exposure)
        tonemap: int                        0 none, 1 ACES filmic (kernels.post)
        sample_cache: wp.array(vec2)  [V*H*W] (or [1] when cache_mode = 0)  raw (roughness,
                                            metallic) samples of this G-buffer
        cache_mode: int                     0 sample every map; 1 sample and store roughness /
                                            metallic in sample_cache; 2 read them from it (the
                                            engine's cache of maps unchanged since mode 1)
        out: wp.array(vec4)        [V*H*W]  (linear rgb, 1.0) on the surface, vec4(0) on background

    Maps are sampled trilinearly (wrap); a material without a map uses 1.0 * factor (emissive:
    the factor; occlusion: 1). The alpha
    channel of base_color_factor reaches the shader as material.alpha but coverage stays 1.0.
    """
    key = (shader_func, launch_bounds, max_registers)
    cached = _SHADE_KERNELS.get(key)
    if cached is not None:
        return cached
    options = {}
    if launch_bounds is not None:
        options["launch_bounds"] = launch_bounds
    if max_registers is not None:
        options["cuda_max_registers"] = max_registers

    @wp.kernel(enable_backward=False, module="unique", **options)
    def shade(
        material: wp.array(dtype=wp.int32),
        position: wp.array(dtype=wp.vec3),
        normal: wp.array(dtype=wp.vec3),
        uv: wp.array(dtype=wp.vec2),
        uv_dx: wp.array(dtype=wp.vec2),
        uv_dy: wp.array(dtype=wp.vec2),
        camera_centers: wp.array(dtype=wp.vec3),
        height: int,
        width: int,
        base_color_map: TextureSet,
        roughness_map: TextureSet,
        metallic_map: TextureSet,
        occlusion_map: TextureSet,
        emissive_map: TextureSet,
        base_color_factor: wp.array(dtype=wp.vec4),
        metallic_factor: wp.array(dtype=float),
        roughness_factor: wp.array(dtype=float),
        emissive_factor: wp.array(dtype=wp.vec3),
        lights: LightRig,
        exposure: float,
        tonemap: int,
        sample_cache: wp.array(dtype=wp.vec2),
        cache_mode: int,
        out: wp.array(dtype=wp.vec4),
    ):
        p = wp.tid()
        m = material[p]
        if m < 0:
            out[p] = wp.vec4(0.0)
            return
        v = p // (height * width)
        t = uv[p]
        tdx = uv_dx[p]
        tdy = uv_dy[p]

        surface = SurfaceSample()
        surface.position = position[p]
        surface.normal = wp.normalize(normal[p])
        surface.uv = t
        view_dir = wp.normalize(camera_centers[v] - surface.position)

        bcf = base_color_factor[m]
        base = wp.vec3(0.0)
        rough = float(0.0)
        metal = float(0.0)
        if cache_mode == 2:
            base = sample_trilinear(base_color_map, m, t, tdx, tdy)
            cached = sample_cache[p]
            rough = cached[0]
            metal = cached[1]
        else:
            base, rough, metal = sample_material_maps(base_color_map, roughness_map, metallic_map, m, t, tdx, tdy)
            if cache_mode == 1:
                sample_cache[p] = wp.vec2(rough, metal)
        mat = MaterialSample()
        mat.base_color = wp.vec3(base[0] * bcf[0], base[1] * bcf[1], base[2] * bcf[2])
        mat.alpha = bcf[3]
        mat.roughness = rough * roughness_factor[m]
        mat.metallic = metal * metallic_factor[m]
        mat.emissive = emissive_factor[m]
        if emissive_map.levels[m] > 0:
            mat.emissive = wp.cw_mul(sample_trilinear(emissive_map, m, t, tdx, tdy), mat.emissive)
        mat.occlusion = 1.0
        if occlusion_map.levels[m] > 0:
            mat.occlusion = sample_trilinear(occlusion_map, m, t, tdx, tdy)[0]

        rgb = post_process(shader_func(surface, view_dir, lights, mat), exposure, tonemap)
        out[p] = wp.vec4(rgb[0], rgb[1], rgb[2], 1.0)

    _SHADE_KERNELS[key] = shade
    return shade
