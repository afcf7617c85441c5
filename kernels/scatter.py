"""UV scatter-add of the per-pixel responses d_p into a per-texel gradient: the transpose of the
engine's trilinear mip sampling (kernels/sampling.py), all views and materials in one launch.

Why it is the gradient. The engine samples texel t with weight S_pt (bilinear weights of the two
mip levels around lambda times the 2x2 box filter D^l of the mip chain), so to first order
d_p = sum_t dL_p/dT_t Z_t with dL_p/dT_t proportional to S_pt, and E[Z_t Z_t'] = delta(t, t')
gives E[d_p Z_t] = dL_p/dT_t: the estimator is unbiased for every texel in the support of S_p.

Minified pixels. The engine sees level l only through Zbar^l = D^l Z (the mip of Z), and a pixel
with finest level l depends on level-0 texels only through their level-l ancestors, so
dL_p/dT_t is the same for all descendants t of a level-l texel k. With D[k, t] = Sum_t' D[k, t']^2
(true for this box filter, odd sizes included) E[d_p Zbar^l_k] = dL_p/dT_t for each descendant
t: same expectation as d_p Z_t, but without injecting noise into the directions the pixel cannot
see (differences between siblings). So each pixel adds d_p to an accumulator pyramid at level
l = floor(lambda), into every level-l texel k of its support (the bilinear taps at l and the
children of the bilinear taps at l + 1); `gather_gradient` then walks every level-0 texel up its
ancestor chain ("pushes" the pyramid down, exactly the transpose of the box filter) and forms
    grad[t, c] = sum_l A^l[anc_l(t)] * Zbar^l[anc_l(t), c] / max(W_t, min_weight),
    W_t = sum_p weight_p * S_pt       (the per-texel footprint weight, summed over pixels),
so E[grad_t] = (d/dT_t sum_p weight_p L_p) / W_t: the true gradient divided per texel by the
summed footprint weight (a per-texel average, as Deliot et al.), a positive diagonal rescaling.

`footprint_weighted = 1` instead adds S_pt * d_p (the literal weighted splat): lower variance
for texels at the edge of footprints, but E[grad_t] = sum_p S_pt dL_p/dT_t / W_t, which weights
the pixels by S_pt once more and so is not a rescaled gradient (tests/test_scatter.py: on an
8x8 texture its mean over draws stalls at cosine ~0.90 with the dense direction, while the
unbiased one reaches 0.98 / 0.995 / 0.999 after 400 / 1600 / 6400 draws).

The level of detail. lambda is not re-derived here: every scatter kernel reads the per-pixel
`lod` that the engine reported in its uv map (`UVMap.lod`, the level its sampler used: the Warp
engine's `mip_lambda`, OpenGL's `textureQueryLod`), so an engine with another LOD formula, a LOD
bias or derivatives of its own is still transposed exactly. What the scatter still assumes of
the sampler: isotropic trilinear filtering over a 2x2 box mip chain with sizes halving (rounded
down), wrap addressing, texel centres at (i + 0.5) / size (docs/engines.md).

Level-0 Z is never stored: it is regenerated from (seed, step, map_id); only its coarse levels
Zbar (a third of the map's size) are built per step by `perturbation_mip_level`, the same box
filter as the engine's build_mip_levels.

Launch order per step and map (mip = warptex.textures.mip_layout(layout), C = channels):
    zero texel_response [mip.size // C] (and texel_weight, when it is recomputed)
    scatter_response                    dim = P
    perturbation_mip_level, l = 1..L-1  dim = (M, max_m level_width[m, l] * level_height[m, l])
    gather_gradient                     dim = (M, max_m width_m * height_m)
The four mip tables are exactly the int32 arrays of warptex.texture_set.TextureSetBuffer
(level_offset, level_width, level_height, levels), so the engine and the scatter share them.
texel_weight depends only on the uv map and the weights: accumulate it once and pass
accumulate_weight = 0 afterwards to halve the atomics.

The fast path (kernels/footprint.py, every step after the first). For a minified pixel
(f > 0) on a level with even sizes (w = 2 w', h = 2 h'), the level-l support is exactly the set of
level-l children of the pixel's 2x2 bilinear taps at level l + 1 (the level-l taps x0, x0 + 1 lie
in [2 j0, 2 j0 + 3] because s_l = 2 s_(l+1) + 0.5), and every child has c > 0 when the level-(l+1)
weights are strictly inside (0, 1). So instead of up to 16 atomics into level l, the pixel adds
d_p once to each of its <= 4 level-(l+1) taps in a second pyramid `parent_response`, and
`gather_gradient` reads parent_response at a texel's level-(l+1) ancestor as part of its level-l
value (times Zbar^l, as before). A magnified pixel (f = 0) adds d_p to its <= 4 positive-weight
taps at level l; anything else (odd or 1-wide levels, a weight of exactly 0 at level l + 1) takes
the exact general path into texel_response. Same estimator, same values up to the order of the
float sums, about 4 atomics per pixel instead of 16 (the scatter was 2.1 of the 5.1 s of the
paper workload on an H200 before).
"""
import warp as wp

from .perturb import rademacher

wp.set_module_options({"enable_backward": False})

_vec6i = wp.types.vector(length=6, dtype=wp.int32)
_vec6 = wp.types.vector(length=6, dtype=wp.float32)


@wp.func
def mip_lambda(uv_dx: wp.vec2, uv_dy: wp.vec2, w0: int, h0: int, levels: int) -> float:
    """Level of detail: log2 of the longer pixel footprint axis in level-0 texels, clamped to
    [0, levels - 1]: the Warp sampler's formula (kernels/sampling.py), used only where an engine
    reports no per-pixel lod (kernels/footprint.footprint_lod)."""
    dx = wp.vec2(uv_dx[0] * float(w0), uv_dx[1] * float(h0))
    dy = wp.vec2(uv_dy[0] * float(w0), uv_dy[1] * float(h0))
    rho2 = wp.max(wp.dot(dx, dx), wp.dot(dy, dy))
    # A zero footprint (magnification limit) must give level 0, not log2(0) = -inf.
    lam = 0.5 * wp.log2(wp.max(rho2, 1.0e-30))
    return wp.clamp(lam, 0.0, float(levels - 1))


@wp.func
def _bilinear_taps(u: float, size: int):
    """Wrapped tap indices and the weight of the second one along one axis, as the engine's
    sample_bilinear computes them (u already wrapped into [0, 1))."""
    s = u * float(size) - 0.5
    f = wp.floor(s)
    t = s - f
    x0 = int(f)
    if x0 < 0:
        x0 = x0 + size
    x1 = x0 + 1
    if x1 >= size:
        x1 = x1 - size
    return x0, x1, t


@wp.func
def _axis_support(u: float, size: int, size_next: int, use_next: int):
    """Level-l coordinates touched along one axis, deduplicated (tiny wrapped levels repeat taps).

    Returns (index, a, b, count): a = bilinear weight at level l, b = weight through level l + 1
    (its bilinear weight times the box-filter weight of the child), both per level-l index.
    """
    cand_x = _vec6i()
    cand_a = _vec6()
    cand_b = _vec6()
    x0, x1, t = _bilinear_taps(u, size)
    cand_x[0] = x0
    cand_a[0] = 1.0 - t
    cand_x[1] = x1
    cand_a[1] = t
    nc = int(2)
    if use_next != 0:
        j0, j1, tn = _bilinear_taps(u, size_next)
        if size == 1:
            # A 1-wide level has a 1-wide parent whose only child is counted twice (clamp).
            cand_x[2] = 0
            cand_b[2] = 1.0
            nc = 3
        else:
            cand_x[2] = 2 * j0
            cand_b[2] = 0.5 * (1.0 - tn)
            cand_x[3] = 2 * j0 + 1
            cand_b[3] = 0.5 * (1.0 - tn)
            cand_x[4] = 2 * j1
            cand_b[4] = 0.5 * tn
            cand_x[5] = 2 * j1 + 1
            cand_b[5] = 0.5 * tn
            nc = 6
    idx = _vec6i()
    a = _vec6()
    b = _vec6()
    n = int(0)
    for i in range(nc):
        found = int(-1)
        for j in range(n):
            if idx[j] == cand_x[i]:
                found = j
        if found < 0:
            idx[n] = cand_x[i]
            a[n] = cand_a[i]
            b[n] = cand_b[i]
            n += 1
        else:
            a[found] = a[found] + cand_a[i]
            b[found] = b[found] + cand_b[i]
    return idx, a, b, n


@wp.func
def _add_level_support(texel_response: wp.array(dtype=float), texel_weight: wp.array(dtype=float), base: int,
                       w: int, h: int, u: float, v: float, w_next: int, h_next: int, use_next: int, f: float,
                       d: float, wgt: float, footprint_weighted: int, accumulate_weight: int):
    """The general support of one pixel at level l (the deduplicated union of its level-l taps
    and the level-l children of its level-(l+1) taps): d_p (or c * d_p) into every level-l texel
    with c > 0, and wgt * c into texel_weight when accumulate_weight = 1."""
    xi, xa, xb, nx = _axis_support(u, w, w_next, use_next)
    yi, ya, yb, ny = _axis_support(v, h, h_next, use_next)
    for j in range(ny):
        for i in range(nx):
            # Trilinear weight of level-l texel (x, y): level l directly plus level l + 1 through
            # the box filter, i.e. c_k with S_pt = c_k * D^l[k, t].
            c = (1.0 - f) * xa[i] * ya[j] + f * xb[i] * yb[j]
            if c > 0.0:
                k = base + yi[j] * w + xi[i]
                if footprint_weighted != 0:
                    wp.atomic_add(texel_response, k, c * d)
                else:
                    wp.atomic_add(texel_response, k, d)
                if accumulate_weight != 0:
                    wp.atomic_add(texel_weight, k, wgt * c)


@wp.kernel(enable_backward=False)
def scatter_response(
    response: wp.array(dtype=float),  # [P] d_p from kernels/loss.pixel_loss (already times weight)
    material: wp.array(dtype=wp.int32),  # [P] -1 = skip
    uv: wp.array(dtype=wp.vec2),  # [P] glTF uv
    lod: wp.array(dtype=float),  # [P] the level of detail the engine's sampler used (UVMap.lod)
    weight: wp.array(dtype=float),  # [P] coverage * mask (the loss's target_weight)
    level_offset: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS] floats, -1 absent (MipLayout)
    level_width: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS]
    level_height: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS]
    levels: wp.array(dtype=wp.int32),  # [M] 0 = material has no such map
    channels: int,
    footprint_weighted: int,  # 0: unbiased (adds d_p), 1: adds S_pt * d_p (see module docstring)
    accumulate_weight: int,  # 0: leave texel_weight untouched (it is static, computed once)
    texel_response: wp.array(dtype=float),  # [mip.size // C] out, accumulated: zero it first
    texel_weight: wp.array(dtype=float),  # [mip.size // C] out, accumulated
):
    """Launch dim = P. Pyramid texel k of level l, material m is level_offset[m, l] // C + y*w + x."""
    p = wp.tid()
    m = material[p]
    if m < 0:
        return
    n_levels = levels[m]
    if n_levels == 0:
        return
    wgt = weight[p]
    d = response[p]
    if wgt == 0.0 or (d == 0.0 and accumulate_weight == 0):
        return
    lam = wp.clamp(lod[p], 0.0, float(n_levels - 1))
    lv = int(wp.floor(lam))
    f = lam - float(lv)
    use_next = int(0)
    if f > 0.0:
        use_next = 1
    w = level_width[m, lv]
    h = level_height[m, lv]
    w_next = w
    h_next = h
    if use_next != 0:
        w_next = level_width[m, lv + 1]
        h_next = level_height[m, lv + 1]
    q = uv[p]
    u = q[0] - wp.floor(q[0])
    v = q[1] - wp.floor(q[1])
    _add_level_support(texel_response, texel_weight, level_offset[m, lv] // channels, w, h, u, v, w_next, h_next,
                       use_next, f, d, wgt, footprint_weighted, accumulate_weight)


@wp.kernel(enable_backward=False)
def perturbation_mip_level(
    seed: int,
    step: int,
    map_id: int,
    level: int,  # >= 1; level - 1 must be done (level 0 is regenerated, never stored)
    level_offset: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS]
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),  # [M]
    channels: int,
    perturbation_mip: wp.array(dtype=float),  # [mip.size] out at `level` (level-0 slots unused)
):
    """Zbar^level = 2x2 box of Zbar^(level-1), child index clamped: the engine's build_mip_levels
    applied to Z. Launch dim = (M, max_m level_width[m, level] * level_height[m, level])."""
    m, i = wp.tid()
    if level >= levels[m]:
        return
    w = level_width[m, level]
    if i >= w * level_height[m, level]:
        return
    x = i % w
    y = i // w
    pw = level_width[m, level - 1]
    ph = level_height[m, level - 1]
    x0 = 2 * x
    x1 = wp.min(2 * x + 1, pw - 1)
    y0 = 2 * y
    y1 = wp.min(2 * y + 1, ph - 1)
    src = level_offset[m, level - 1]
    dst = level_offset[m, level] + i * channels
    for c in range(channels):
        o00 = src + (y0 * pw + x0) * channels + c
        o10 = src + (y0 * pw + x1) * channels + c
        o01 = src + (y1 * pw + x0) * channels + c
        o11 = src + (y1 * pw + x1) * channels + c
        s = float(0.0)
        if level == 1:
            s = (
                rademacher(seed, step, map_id, o00)
                + rademacher(seed, step, map_id, o10)
                + rademacher(seed, step, map_id, o01)
                + rademacher(seed, step, map_id, o11)
            )
        else:
            s = perturbation_mip[o00] + perturbation_mip[o10] + perturbation_mip[o01] + perturbation_mip[o11]
        perturbation_mip[dst + c] = 0.25 * s


@wp.func
def ancestor_step(level_offset: wp.array2d(dtype=wp.int32), level_width: wp.array2d(dtype=wp.int32),
                  level_height: wp.array2d(dtype=wp.int32), m: int, lv: int, x: int, y: int, box: float,
                  channels: int):
    """One step of a level-0 texel's walk up the mip chain: its level-lv ancestor (x, y), the
    box-filter weight D^lv[anc, t] so far, and the ancestor's pyramid index (-1: none, the last
    row or column of an odd size rounds down, so no coarser level sees it)."""
    if level_width[m, lv - 1] > 1:
        x = x // 2
        box = box * 0.5
    if level_height[m, lv - 1] > 1:
        y = y // 2
        box = box * 0.5
    w = level_width[m, lv]
    k = int(-1)
    if x < w and y < level_height[m, lv]:
        k = level_offset[m, lv] // channels + y * w + x
    return x, y, box, k


@wp.kernel(enable_backward=False)
def gather_gradient(
    texel_response: wp.array(dtype=float),  # [mip.size // C] from scatter_response(_parents)
    parent_response: wp.array(dtype=float),  # [mip.size // C] from kernels/footprint (or zeros)
    texel_weight: wp.array(dtype=float),  # [mip.size // C]
    perturbation_mip: wp.array(dtype=float),  # [mip.size] from perturbation_mip_level
    seed: int,
    step: int,
    map_id: int,
    level_offset: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS]
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),  # [M]
    channels: int,
    footprint_weighted: int,  # as given to scatter_response
    min_weight: float,  # normalize by max(W_t, min_weight); W_t = 0 gives 0
    grad: wp.array(dtype=float),  # [layout.size] out, MapLayout order
    grad_weight: wp.array(dtype=float),  # [layout.size // C] out, W_t
):
    """Push the pyramid down to level 0 (gather form: each texel walks up its ancestors), times
    Z / Zbar, normalized by the summed footprint weight. The level-l value of a texel is
    texel_response at its level-l ancestor plus parent_response at its level-(l+1) ancestor (the
    fast scatter's entries, see the module docstring). Launch dim = (M, max_m width_m * height_m)."""
    m, i = wp.tid()
    n_levels = levels[m]
    if n_levels == 0:
        return
    w0 = level_width[m, 0]
    if i >= w0 * level_height[m, 0]:
        return
    off0 = level_offset[m, 0]
    k0 = off0 // channels + i
    r0 = texel_response[k0]
    wsum = texel_weight[k0]
    z = wp.vec3(0.0)  # Zbar^l at the level-l ancestor (Z itself at level 0)
    for c in range(channels):
        z[c] = rademacher(seed, step, map_id, off0 + i * channels + c)
    acc = z * r0
    x = i % w0
    y = i // w0
    box = float(1.0)  # D^l[anc_l(t), t], the box-filter weight of t in its level-l ancestor
    for lv in range(1, n_levels):
        x, y, box, k = ancestor_step(level_offset, level_width, level_height, m, lv, x, y, box, channels)
        if k < 0:
            break
        # Pixels of level lv - 1 that went through their parent taps: times Zbar^(lv-1).
        acc = acc + z * parent_response[k]
        r = texel_response[k]
        wsum += texel_weight[k] * box
        if footprint_weighted != 0:
            r = r * box
        zo = k * channels  # level offsets are whole texels
        for c in range(channels):
            z[c] = perturbation_mip[zo + c]
        acc = acc + z * r
    grad_weight[k0] = wsum
    scale = float(0.0)
    if wsum > 0.0:
        scale = 1.0 / wp.max(wsum, min_weight)
    for c in range(channels):
        grad[off0 + i * channels + c] = acc[c] * scale


@wp.func
def _parent_index(level_width: wp.array2d(dtype=wp.int32), level_height: wp.array2d(dtype=wp.int32),
                  level_offset: wp.array2d(dtype=wp.int32), m: int, level: int, n_levels: int, x: int, y: int,
                  channels: int) -> int:
    """Pyramid texel index (in texels) of the level-(level+1) parent of texel (x, y) of `level`, -1
    when it has none (top level, or the last row/column of an odd size): the walk of
    gather_gradient, one step."""
    if level + 1 >= n_levels:
        return -1
    px = x
    py = y
    if level_width[m, level] > 1:
        px = x // 2
    if level_height[m, level] > 1:
        py = y // 2
    w = level_width[m, level + 1]
    if px >= w or py >= level_height[m, level + 1]:
        return -1
    return level_offset[m, level + 1] // channels + py * w + px


@wp.kernel(enable_backward=False)
def accumulate_down(
    texel_response: wp.array(dtype=float),  # [mip.size // C]
    parent_response: wp.array(dtype=float),  # [mip.size // C]
    level: int,  # >= 1, from the coarsest down; level + 1 must be done
    level_offset: wp.array2d(dtype=wp.int32),
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    channels: int,
    perturbation_mip: wp.array(dtype=float),  # [mip.size] in: Zbar at `level`; out: S at `level`
):
    """The unweighted gather's coarse part, top-down, in place of Zbar (no longer needed once
    perturbation_mip_level has built every level):
        S^l[j] = (A^l[j] + B^(l+1)[parent(j)]) * Zbar^l[j] + S^(l+1)[parent(j)]
    (A = texel_response, B = parent_response, terms with no parent dropped), so a level-0 texel's
    gradient needs its level-1 parent's S only, not a walk over every ancestor.
    Launch dim = (M, max_m level_width[m, level] * level_height[m, level])."""
    m, i = wp.tid()
    n_levels = levels[m]
    if level >= n_levels:
        return
    w = level_width[m, level]
    if i >= w * level_height[m, level]:
        return
    x = i % w
    y = i // w
    k = level_offset[m, level] // channels + i
    parent = _parent_index(level_width, level_height, level_offset, m, level, n_levels, x, y, channels)
    r = texel_response[k]
    if parent >= 0:
        r = r + parent_response[parent]
    zo = level_offset[m, level] + i * channels
    for c in range(channels):
        s = r * perturbation_mip[zo + c]
        if parent >= 0:
            s = s + perturbation_mip[parent * channels + c]
        perturbation_mip[zo + c] = s


@wp.kernel(enable_backward=False)
def gather_gradient_accumulated(
    texel_response: wp.array(dtype=float),  # [mip.size // C]
    parent_response: wp.array(dtype=float),  # [mip.size // C]
    accumulated: wp.array(dtype=float),  # [mip.size] S from accumulate_down (levels >= 1)
    texel_weight_sum: wp.array(dtype=float),  # [layout.size // C] W_t from a first gather_gradient
    seed: int,
    step: int,
    map_id: int,
    level_offset: wp.array2d(dtype=wp.int32),
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    channels: int,
    min_weight: float,
    grad: wp.array(dtype=float),  # [layout.size] out
):
    """gather_gradient (footprint_weighted = 0) once the static W_t are known and the coarse
    levels are accumulated: grad[t] = ((A^0[t] + B^1[parent]) Z_t + S^1[parent]) / max(W_t, min_weight).
    Launch dim = (M, max_m width_m * height_m)."""
    m, i = wp.tid()
    n_levels = levels[m]
    if n_levels == 0:
        return
    w0 = level_width[m, 0]
    if i >= w0 * level_height[m, 0]:
        return
    off0 = level_offset[m, 0]
    k0 = off0 // channels + i
    parent = _parent_index(level_width, level_height, level_offset, m, 0, n_levels, i % w0, i // w0, channels)
    r = texel_response[k0]
    if parent >= 0:
        r = r + parent_response[parent]
    wsum = texel_weight_sum[k0]
    scale = float(0.0)
    if wsum > 0.0:
        scale = 1.0 / wp.max(wsum, min_weight)
    for c in range(channels):
        g = r * rademacher(seed, step, map_id, off0 + i * channels + c)
        if parent >= 0:
            g = g + accumulated[parent * channels + c]
        grad[off0 + i * channels + c] = g * scale
