"""Mip-mapped texture sampling of the packed maps (docs/architecture.md, "Texture sampling"):
the `TextureSet` struct, the mip-building kernel and bilinear/trilinear `@wp.func`s, wrap addressing.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.struct
class TextureSet:
    """One map kind with its mip chains, all materials (layout: `warptex.textures.mip_layout`).

    texels: [mip.size] float32, level-major, channel-interleaved; level 0 is the flat MapLayout.
    level_offset: [M, MAX_MIP_LEVELS] int32, start (floats) of level l of material m, -1 if absent.
    level_width, level_height: [M, MAX_MIP_LEVELS] int32, 0 if absent.
    levels: [M] int32, mip level count, 0 = material has no such map.
    channels: 1 or 3.
    """

    texels: wp.array(dtype=float)
    level_offset: wp.array2d(dtype=wp.int32)
    level_width: wp.array2d(dtype=wp.int32)
    level_height: wp.array2d(dtype=wp.int32)
    levels: wp.array(dtype=wp.int32)
    channels: int


MIP_LEVELS_PER_LAUNCH = 2
"""Most levels `build_mip_levels` makes in one launch: a level-(first + k) texel reads 4^(k+1)
texels of level first - 1 in one thread, so each level a launch adds a pass over the source and
the deepest level's threads a serial chain of loads. Measured at the paper's workload against a
launch per level, each pair in one call on one H100 (docs/performance.md "Session 21"): four
levels a launch from level 0 on raised the render stage from 3.31 to 3.64 ms a step, four a
launch from 512^2 sources on to 3.42 (the deepest threads' 256 loads a channel; 0.2-0.4 s on the
wall), two a launch from 512^2 on 3.30 -> 3.28 (wall time level). Four a launch did lift the
quick size's host-bound steps (455 -> 511, 466 -> 541 steps/s), two did not measurably (477 ->
507, 497 -> 480): two keeps the paper's workload where it was with 14 mip launches a step
instead of 22."""

assert MIP_LEVELS_PER_LAUNCH in (1, 2)  # build_mip_levels has a sum for the first two levels only

MIP_GROUP_SOURCE_TEXELS = 512 * 512
"""Levels are made several a launch only from a source level of at most this many texels: on a
larger one the extra pass costs more GPU time than the launch it saves."""


@wp.func
def _stored(ts: TextureSet, m: int, lv: int, x: int, y: int, c: int) -> float:
    return ts.texels[ts.level_offset[m, lv] + (y * ts.level_width[m, lv] + x) * ts.channels + c]


@wp.func
def _children(ts: TextureSet, m: int, lv: int, x: int, y: int) -> wp.vec4i:
    """(x0, x1, y0, y1) of texel (x, y) of level lv in level lv - 1: a 2x2 box, the child index
    clamped. Clamping only matters when the parent is 1 texel wide/high along an axis (the other
    axis still halves); odd sizes otherwise drop their last row/column, as sizes round down."""
    pw = ts.level_width[m, lv - 1]
    ph = ts.level_height[m, lv - 1]
    return wp.vec4i(2 * x, wp.min(2 * x + 1, pw - 1), 2 * y, wp.min(2 * y + 1, ph - 1))


@wp.func
def _box1(ts: TextureSet, m: int, lv: int, x: int, y: int, c: int) -> float:
    """Texel (x, y) of level lv from the stored level lv - 1: 0.25 (t00 + t10 + t01 + t11), in that order."""
    k = _children(ts, m, lv, x, y)
    s = _stored(ts, m, lv - 1, k[0], k[2], c) + _stored(ts, m, lv - 1, k[1], k[2], c) \
        + _stored(ts, m, lv - 1, k[0], k[3], c) + _stored(ts, m, lv - 1, k[1], k[3], c)
    return 0.25 * s


@wp.func
def _box2(ts: TextureSet, m: int, lv: int, x: int, y: int, c: int) -> float:
    k = _children(ts, m, lv, x, y)
    s = _box1(ts, m, lv - 1, k[0], k[2], c) + _box1(ts, m, lv - 1, k[1], k[2], c) \
        + _box1(ts, m, lv - 1, k[0], k[3], c) + _box1(ts, m, lv - 1, k[1], k[3], c)
    return 0.25 * s


@wp.kernel(enable_backward=False)
def build_mip_levels(ts: TextureSet, first: int):
    """Levels first .. first + count - 1 (count <= MIP_LEVELS_PER_LAUNCH) of every material from
    the stored level first - 1, each texel by the same sums in the same order as a launch per
    level would take them (the 0.25 scalings are exact, so the chain is the level-by-level one bit
    for bit: tests/test_sampling.py against the float32 reference).

    Launch dim = (M, count, max over materials of the texels of level `first`)."""
    m, k, i = wp.tid()
    lv = first + k
    if lv >= ts.levels[m]:
        return
    w = ts.level_width[m, lv]
    if i >= w * ts.level_height[m, lv]:
        return
    x = i % w
    y = i // w
    dst = ts.level_offset[m, lv] + i * ts.channels
    for c in range(ts.channels):
        value = float(0.0)
        if k == 0:
            value = _box1(ts, m, lv, x, y, c)
        else:  # k == 1: MIP_LEVELS_PER_LAUNCH is 2
            value = _box2(ts, m, lv, x, y, c)
        ts.texels[dst + c] = value


@wp.func
def fetch_texel(ts: TextureSet, base: int, index: int) -> wp.vec3:
    """Texel `index` of the level starting at float `base`; a 1-channel value v comes back as (v, v, v)."""
    if ts.channels == 3:
        o = base + index * 3
        return wp.vec3(ts.texels[o], ts.texels[o + 1], ts.texels[o + 2])
    t = ts.texels[base + index]
    return wp.vec3(t, t, t)


@wp.func
def level_taps(level_width: int, level_height: int, uv: wp.vec2):
    """The wrapped bilinear taps at one level: the texel indices (00, 10, 01, 11) of the 2x2
    footprint and the blend weights (tx, ty). Wrapping the uv into [0, 1) first keeps float32
    precision for large tiled uvs; after it the integer coordinate can only fall off the low (-1)
    or high (w) edge by one texel."""
    w = level_width
    h = level_height
    u = uv[0] - wp.floor(uv[0])
    v = uv[1] - wp.floor(uv[1])
    sx = u * float(w) - 0.5
    sy = v * float(h) - 0.5
    fx = wp.floor(sx)
    fy = wp.floor(sy)
    x0 = int(fx)
    y0 = int(fy)
    if x0 < 0:
        x0 = x0 + w
    if y0 < 0:
        y0 = y0 + h
    x1 = x0 + 1
    y1 = y0 + 1
    if x1 >= w:
        x1 = x1 - w
    if y1 >= h:
        y1 = y1 - h
    return wp.vec4i(y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1), wp.vec2(sx - fx, sy - fy)


@wp.func
def blend_level(ts: TextureSet, material: int, level: int, i00: int, i10: int, i01: int, i11: int,
                tx: float, ty: float) -> wp.vec3:
    """The bilinear blend of four texel indices of `level`."""
    base = ts.level_offset[material, level]
    c00 = fetch_texel(ts, base, i00)
    c10 = fetch_texel(ts, base, i10)
    c01 = fetch_texel(ts, base, i01)
    c11 = fetch_texel(ts, base, i11)
    top = c00 + (c10 - c00) * tx
    bottom = c01 + (c11 - c01) * tx
    return top + (bottom - top) * ty


@wp.func
def sample_bilinear(ts: TextureSet, material: int, level: int, uv: wp.vec2) -> wp.vec3:
    """Bilinear sample of mip `level` (clamped to the chain) of `material` at glTF `uv`, wrap addressing.

    Returns vec3 (1-channel maps: (v, v, v)); vec3(1.0) when material < 0 or it has no such map,
    so that the glTF rule value = texture * factor falls back to the factor.
    """
    if material < 0:
        return wp.vec3(1.0)
    n_levels = ts.levels[material]
    if n_levels == 0:
        return wp.vec3(1.0)
    lv = wp.clamp(level, 0, n_levels - 1)
    taps, t = level_taps(ts.level_width[material, lv], ts.level_height[material, lv], uv)
    return blend_level(ts, material, lv, taps[0], taps[1], taps[2], taps[3], t[0], t[1])


@wp.func
def mip_lambda(ts: TextureSet, material: int, uv_dx: wp.vec2, uv_dy: wp.vec2) -> float:
    """GPU level of detail: log2 of the longer pixel footprint axis in level-0 texels, clamped to
    [0, levels - 1]; 0 for a material without the map."""
    if material < 0:
        return 0.0
    n_levels = ts.levels[material]
    if n_levels == 0:
        return 0.0
    w0 = float(ts.level_width[material, 0])
    h0 = float(ts.level_height[material, 0])
    dx = wp.vec2(uv_dx[0] * w0, uv_dx[1] * h0)
    dy = wp.vec2(uv_dy[0] * w0, uv_dy[1] * h0)
    rho2 = wp.max(wp.dot(dx, dx), wp.dot(dy, dy))
    # A zero footprint (magnification limit) must give level 0, not log2(0) = -inf.
    lam = 0.5 * wp.log2(wp.max(rho2, 1.0e-30))
    return wp.clamp(lam, 0.0, float(n_levels - 1))


@wp.func
def sample_trilinear(ts: TextureSet, material: int, uv: wp.vec2, uv_dx: wp.vec2, uv_dy: wp.vec2) -> wp.vec3:
    """Trilinear sample: bilinear on the two mips around `mip_lambda`, blended linearly.

    uv_dx, uv_dy: d uv / d pixel x and y. Same fallback as `sample_bilinear` (vec3(1.0)).
    """
    lam = mip_lambda(ts, material, uv_dx, uv_dy)
    l0 = int(wp.floor(lam))
    t = lam - float(l0)
    c0 = sample_bilinear(ts, material, l0, uv)
    if t > 0.0:
        c1 = sample_bilinear(ts, material, l0 + 1, uv)
        return c0 + (c1 - c0) * t
    return c0


@wp.func
def same_chain(a: TextureSet, b: TextureSet, material: int) -> bool:
    """Whether two maps of `material` have the same level-0 size (hence the same mip chain), so
    their trilinear samples share the level of detail, the taps and the weights."""
    if b.levels[material] != a.levels[material]:
        return False
    return b.level_width[material, 0] == a.level_width[material, 0] and (
        b.level_height[material, 0] == a.level_height[material, 0])


@wp.func
def sample_material_maps(base_map: TextureSet, rough_map: TextureSet, metal_map: TextureSet, material: int,
                         uv: wp.vec2, uv_dx: wp.vec2, uv_dy: wp.vec2):
    """(base colour vec3, roughness, metallic): the three `sample_trilinear`s, bit for bit, with
    the level of detail and the taps computed once for the maps that share base colour's chain
    (glTF keeps roughness and metallic in one texture, usually of the base colour's size), so the
    common case does one set of index arithmetic instead of three."""
    if material < 0 or base_map.levels[material] == 0:
        return (sample_trilinear(base_map, material, uv, uv_dx, uv_dy),
                sample_trilinear(rough_map, material, uv, uv_dx, uv_dy)[0],
                sample_trilinear(metal_map, material, uv, uv_dx, uv_dy)[0])
    share_r = same_chain(base_map, rough_map, material)
    share_m = same_chain(base_map, metal_map, material)
    lam = mip_lambda(base_map, material, uv_dx, uv_dy)
    l0 = int(wp.floor(lam))
    t = lam - float(l0)
    n_levels = base_map.levels[material]
    lv = wp.clamp(l0, 0, n_levels - 1)
    taps, f = level_taps(base_map.level_width[material, lv], base_map.level_height[material, lv], uv)
    base = blend_level(base_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])
    rough = float(1.0)
    metal = float(1.0)
    if share_r:
        rough = blend_level(rough_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])[0]
    if share_m:
        metal = blend_level(metal_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])[0]
    if t > 0.0:
        lv = wp.clamp(l0 + 1, 0, n_levels - 1)
        taps, f = level_taps(base_map.level_width[material, lv], base_map.level_height[material, lv], uv)
        base1 = blend_level(base_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])
        base = base + (base1 - base) * t
        if share_r:
            rough1 = blend_level(rough_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])[0]
            rough = rough + (rough1 - rough) * t
        if share_m:
            metal1 = blend_level(metal_map, material, lv, taps[0], taps[1], taps[2], taps[3], f[0], f[1])[0]
            metal = metal + (metal1 - metal) * t
    if not share_r:
        rough = sample_trilinear(rough_map, material, uv, uv_dx, uv_dy)[0]
    if not share_m:
        metal = sample_trilinear(metal_map, material, uv, uv_dx, uv_dy)[0]
    return base, rough, metal


@wp.kernel(enable_backward=False)
def sampler_lod(ts: TextureSet, material: wp.array(dtype=wp.int32), uv_dx: wp.array(dtype=wp.vec2),
                uv_dy: wp.array(dtype=wp.vec2), lod: wp.array(dtype=float)):
    """The level of detail `sample_trilinear` uses at each pixel: what the engine reports in its
    uv map (`UVMap.lod`) so that the optimizer's scatter transposes exactly this sampler. dim = P."""
    p = wp.tid()
    lod[p] = mip_lambda(ts, material[p], uv_dx[p], uv_dy[p])
