"""Image-based lighting funcs: SH9 diffuse irradiance, prefiltered equirectangular radiance and
the split-sum BRDF table, as real-time engines light with an environment (docs/shading.md).

The tables are built on the host (`warptex.lights.Environment`); these funcs only look them up.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

INV_PI = wp.constant(0.318309886183791)
INV_TWO_PI = wp.constant(0.159154943091895)


@wp.struct
class Environment:
    """An environment's lighting tables; `levels == 0` means no environment (every lookup is 0).

    sh: [9] linear rgb SH9 coefficients of irradiance / pi (cosine-convolved; Unity's convention:
        a white Lambert surface under a uniform environment of radiance L shows L), intensity included.
    radiance: flat float32, the prefiltered equirectangular levels one after another, rgb
        interleaved; level l starts at level_offset[l] and is level_width[l] x level_height[l].
        Level l holds the radiance convolved with GGX of perceptual roughness l / (levels - 1)
        (level 0: the environment itself). Intensity included.
    brdf: [brdf_size * brdf_size] split-sum (A, B): row i = perceptual roughness i / (size - 1),
        column j = n.v = j / (size - 1); specular = radiance * (F0 * A + B).
    """

    sh: wp.array(dtype=wp.vec3)
    radiance: wp.array(dtype=float)
    level_offset: wp.array(dtype=wp.int32)
    level_width: wp.array(dtype=wp.int32)
    level_height: wp.array(dtype=wp.int32)
    levels: int
    brdf: wp.array(dtype=wp.vec2)
    brdf_size: int


@wp.func
def sh9_irradiance(env: Environment, n: wp.vec3) -> wp.vec3:
    """Irradiance / pi arriving at a surface of unit normal n (world axes, real SH basis)."""
    x = n[0]
    y = n[1]
    z = n[2]
    c = env.sh
    e = c[0] * 0.282095
    e = e + c[1] * (0.488603 * y) + c[2] * (0.488603 * z) + c[3] * (0.488603 * x)
    e = e + c[4] * (1.092548 * x * y) + c[5] * (1.092548 * y * z) + c[6] * (0.315392 * (3.0 * z * z - 1.0))
    e = e + c[7] * (1.092548 * x * z) + c[8] * (0.546274 * (x * x - y * y))
    return wp.vec3(wp.max(e[0], 0.0), wp.max(e[1], 0.0), wp.max(e[2], 0.0))


@wp.func
def equirect_uv(d: wp.vec3) -> wp.vec2:
    """Equirectangular coordinates of unit direction d (y up): u = 0.5 + atan2(x, -z) / 2pi
    (u = 0.5 looks along -z), v = acos(y) / pi (v = 0 straight up); (0, 0) the image's top-left."""
    u = 0.5 + wp.atan2(d[0], -d[2]) * INV_TWO_PI
    v = wp.acos(wp.clamp(d[1], -1.0, 1.0)) * INV_PI
    return wp.vec2(u, v)


@wp.func
def sample_equirect(env: Environment, level: int, uv: wp.vec2) -> wp.vec3:
    """Bilinear sample of one radiance level: u wraps around, v clamps at the poles."""
    w = env.level_width[level]
    h = env.level_height[level]
    base = env.level_offset[level]
    sx = (uv[0] - wp.floor(uv[0])) * float(w) - 0.5
    sy = wp.clamp(uv[1] * float(h) - 0.5, 0.0, float(h - 1))
    fx = wp.floor(sx)
    fy = wp.floor(sy)
    tx = sx - fx
    ty = sy - fy
    x0 = int(fx)
    if x0 < 0:
        x0 = x0 + w
    x1 = x0 + 1
    if x1 >= w:
        x1 = x1 - w
    y0 = int(fy)
    y1 = wp.min(y0 + 1, h - 1)
    o00 = base + (y0 * w + x0) * 3
    o10 = base + (y0 * w + x1) * 3
    o01 = base + (y1 * w + x0) * 3
    o11 = base + (y1 * w + x1) * 3
    r = env.radiance
    c00 = wp.vec3(r[o00], r[o00 + 1], r[o00 + 2])
    c10 = wp.vec3(r[o10], r[o10 + 1], r[o10 + 2])
    c01 = wp.vec3(r[o01], r[o01 + 1], r[o01 + 2])
    c11 = wp.vec3(r[o11], r[o11 + 1], r[o11 + 2])
    top = c00 + (c10 - c00) * tx
    bottom = c01 + (c11 - c01) * tx
    return top + (bottom - top) * ty


@wp.func
def prefiltered_radiance(env: Environment, d: wp.vec3, perceptual_roughness: float) -> wp.vec3:
    """Radiance arriving along the reflection direction d, prefiltered for the roughness: the
    two levels around lod = roughness * (levels - 1), blended linearly."""
    lod = wp.clamp(perceptual_roughness, 0.0, 1.0) * float(env.levels - 1)
    l0 = int(wp.floor(lod))
    t = lod - float(l0)
    uv = equirect_uv(d)
    c0 = sample_equirect(env, l0, uv)
    if t > 0.0:
        c1 = sample_equirect(env, wp.min(l0 + 1, env.levels - 1), uv)
        return c0 + (c1 - c0) * t
    return c0


@wp.func
def split_sum_brdf(env: Environment, nv: float, perceptual_roughness: float) -> wp.vec2:
    """(A, B) of the split-sum table at (n.v, roughness), bilinear, clamped to the table."""
    s = env.brdf_size
    last = float(s - 1)
    fx = wp.clamp(nv, 0.0, 1.0) * last
    fy = wp.clamp(perceptual_roughness, 0.0, 1.0) * last
    x0 = wp.min(int(fx), s - 2)
    y0 = wp.min(int(fy), s - 2)
    tx = fx - float(x0)
    ty = fy - float(y0)
    a00 = env.brdf[y0 * s + x0]
    a10 = env.brdf[y0 * s + x0 + 1]
    a01 = env.brdf[(y0 + 1) * s + x0]
    a11 = env.brdf[(y0 + 1) * s + x0 + 1]
    top = a00 + (a10 - a00) * tx
    bottom = a01 + (a11 - a01) * tx
    return top + (bottom - top) * ty


@wp.func
def environment_lighting(env: Environment, n: wp.vec3, view_dir: wp.vec3, diffuse_albedo: wp.vec3, f0: wp.vec3,
                         perceptual_roughness: float) -> wp.vec3:
    """Diffuse + split-sum specular image-based lighting of one shading point (before occlusion):
    diffuse_albedo * irradiance(n) + prefiltered(reflect(-v, n), roughness) * (f0 * A + B)."""
    if env.levels == 0:
        return wp.vec3(0.0)
    nv = wp.max(wp.dot(n, view_dir), 1.0e-4)
    r = n * (2.0 * wp.dot(n, view_dir)) - view_dir
    ab = split_sum_brdf(env, nv, perceptual_roughness)
    spec = prefiltered_radiance(env, wp.normalize(r), perceptual_roughness)
    return wp.cw_mul(diffuse_albedo, sh9_irradiance(env, n)) + wp.cw_mul(spec, f0 * ab[0] + wp.vec3(ab[1]))
