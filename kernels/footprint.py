"""The scatter's fast path (kernels/scatter.py, "The fast path"): per covered pixel, the <= 4
accumulator entries its response goes to, listed once per uv map and reused every step.

The uv map of a static mesh and camera batch never changes, so neither does which pyramid
texels a pixel's d_p is added to. `footprint_count` + a scan + `footprint_fill` list, for every
pixel on a textured material, its pixel index and its targets: indices into the combined
accumulator [texel_response | parent_response] (2 N floats, N = mip.size // C), -1 for none, or
(-2, ..) for a pixel that needs the general support (odd or 1-wide levels, a weight of exactly 0
at level l + 1), from the engine-reported level of detail (`UVMap.lod`). `scatter_footprints` then reads d_p and adds it to its targets: 4 atomics and
no level-of-detail, wrap or table arithmetic per pixel and step, and no thread for the
background. Pixels of weight 0 have d_p = 0 (kernels/loss) and are skipped.
"""
import warp as wp

from .scatter import _add_level_support, _bilinear_taps, mip_lambda

wp.set_module_options({"enable_backward": False})

GENERAL = wp.constant(-2)


@wp.func
def footprint_targets(m: int, q: wp.vec2, lod: float, level_offset: wp.array2d(dtype=wp.int32),
                      level_width: wp.array2d(dtype=wp.int32), level_height: wp.array2d(dtype=wp.int32),
                      n_levels: int, channels: int, n_texels: int) -> wp.vec4i:
    """The combined-accumulator targets of a pixel on material m (which has the map)."""
    lam = wp.clamp(lod, 0.0, float(n_levels - 1))
    lv = int(wp.floor(lam))
    f = lam - float(lv)
    w = level_width[m, lv]
    h = level_height[m, lv]
    u = q[0] - wp.floor(q[0])
    v = q[1] - wp.floor(q[1])
    out = wp.vec4i(-1, -1, -1, -1)
    if f > 0.0:
        w_next = level_width[m, lv + 1]
        h_next = level_height[m, lv + 1]
        if w == 2 * w_next and h == 2 * h_next:
            x0, x1, tx = _bilinear_taps(u, w_next)
            y0, y1, ty = _bilinear_taps(v, h_next)
            if (x0 == x1 or tx > 0.0) and (y0 == y1 or ty > 0.0):
                # Parent taps: the parent_response half of the accumulator.
                base = n_texels + level_offset[m, lv + 1] // channels
                out[0] = base + y0 * w_next + x0
                if x1 != x0:
                    out[1] = base + y0 * w_next + x1
                if y1 != y0:
                    out[2] = base + y1 * w_next + x0
                    if x1 != x0:
                        out[3] = base + y1 * w_next + x1
                return out
        out[0] = GENERAL
        return out
    # Magnified (or exactly on a level): the bilinear taps with a positive weight.
    x0, x1, tx = _bilinear_taps(u, w)
    y0, y1, ty = _bilinear_taps(v, h)
    base = level_offset[m, lv] // channels
    has_x1 = x1 != x0 and tx > 0.0
    has_y1 = y1 != y0 and ty > 0.0
    out[0] = base + y0 * w + x0
    if has_x1:
        out[1] = base + y0 * w + x1
    if has_y1:
        out[2] = base + y1 * w + x0
        if has_x1:
            out[3] = base + y1 * w + x1
    return out


@wp.kernel(enable_backward=False)
def footprint_count(material: wp.array(dtype=wp.int32), levels: wp.array(dtype=wp.int32),
                    listed: wp.array(dtype=wp.int32)):
    """listed[p] = 1 for a pixel on a material that has the map, else 0. dim = P."""
    p = wp.tid()
    m = material[p]
    flag = int(0)
    if m >= 0:
        if levels[m] > 0:
            flag = 1
    listed[p] = flag


@wp.kernel(enable_backward=False)
def footprint_fill(
    material: wp.array(dtype=wp.int32),  # [P]
    uv: wp.array(dtype=wp.vec2),  # [P]
    lod: wp.array(dtype=float),  # [P] UVMap.lod of this map
    level_offset: wp.array2d(dtype=wp.int32),
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    channels: int,
    n_texels: int,  # N = mip.size // C
    listed: wp.array(dtype=wp.int32),  # [P] from footprint_count
    position: wp.array(dtype=wp.int32),  # [P] exclusive scan of listed
    pixel: wp.array(dtype=wp.int32),  # [n] out: pixel index of entry i (ascending)
    targets: wp.array(dtype=wp.vec4i),  # [n] out
):
    """dim = P."""
    p = wp.tid()
    if listed[p] == 0:
        return
    m = material[p]
    i = position[p]
    pixel[i] = p
    targets[i] = footprint_targets(m, uv[p], lod[p], level_offset, level_width, level_height, levels[m],
                                   channels, n_texels)


@wp.kernel(enable_backward=False)
def scatter_footprints(
    response: wp.array(dtype=float),  # [P] d_p (0 where the weight is 0)
    pixel: wp.array(dtype=wp.int32),  # [n]
    targets: wp.array(dtype=wp.vec4i),  # [n]
    material: wp.array(dtype=wp.int32),  # [P] (the general path only)
    uv: wp.array(dtype=wp.vec2),
    lod: wp.array(dtype=float),
    level_offset: wp.array2d(dtype=wp.int32),
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    channels: int,
    accumulator: wp.array(dtype=float),  # [2 N] out, accumulated (zero it first): texel | parent
):
    """dim = n listed pixels."""
    i = wp.tid()
    p = pixel[i]
    d = response[p]
    if d == 0.0:
        return
    t = targets[i]
    if t[0] == GENERAL:
        m = material[p]
        n_levels = levels[m]
        lam = wp.clamp(lod[p], 0.0, float(n_levels - 1))
        lv = int(wp.floor(lam))
        q = uv[p]
        # Only minified pixels (f > 0, lv + 1 < n_levels) take the general path.
        _add_level_support(accumulator, accumulator, level_offset[m, lv] // channels, level_width[m, lv],
                           level_height[m, lv], q[0] - wp.floor(q[0]), q[1] - wp.floor(q[1]),
                           level_width[m, lv + 1], level_height[m, lv + 1], 1, lam - float(lv), d, 1.0, 0, 0)
        return
    for k in range(4):
        if t[k] >= 0:
            wp.atomic_add(accumulator, t[k], d)


@wp.kernel(enable_backward=False)
def footprint_lod(
    material: wp.array(dtype=wp.int32),  # [P]
    uv_dx: wp.array(dtype=wp.vec2),  # [P] d uv / d pixel x
    uv_dy: wp.array(dtype=wp.vec2),  # [P]
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    lod: wp.array(dtype=float),  # [P] out
):
    """The level of detail an isotropic trilinear sampler picks from the uv footprint
    (`scatter.mip_lambda`): the stand-in for an engine whose uv map reports no `lod`. dim = P."""
    p = wp.tid()
    m = material[p]
    out = float(0.0)
    if m >= 0:
        n_levels = levels[m]
        if n_levels > 0:
            out = mip_lambda(uv_dx[p], uv_dy[p], level_width[m, 0], level_height[m, 0], n_levels)
    lod[p] = out
