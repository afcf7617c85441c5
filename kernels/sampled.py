"""The sampled estimator's scatter (docs/method.md, "Gradient estimation"): per-pixel responses
handed to the texels with the sampler's own trilinear weights, all views and materials in one
launch, and the gather that carries the mip pyramid down to level 0.

The estimator. Every texel of a map moves by the same eps * zeta_c per channel c (one Rademacher
sign per channel and step, kernels/perturb.perturb_channels). A mip chain of a constant map is
that constant on every level, so every pixel's sampled value moves by exactly eps * zeta_c, and
the engine's response at pixel p is the derivative of its output with respect to the pixel's
own sampled texture value: no finite-difference cross-talk between the texels a pixel shares.
The chain rule through the sampler is then applied exactly, with the weights S_pt the texel
estimator's support already assumes (isotropic trilinear over a 2x2 box mip chain, wrap
addressing, texel centres at (i + 0.5) / size; kernels/scatter.py, docs/engines.md):
    grad[t, c] = zeta_c * sum_p S_pt r_pc / max(W_t, min_weight),   W_t = sum_p w_p S_pt,
with r_pc (kernels/loss.pixel_loss_update, channel_response) either w_p g_pc dI_pc (per channel:
exact where channel c of the map moves only channel c of the pixel, e.g. base colour under
lambert, any per-channel tone curve) or w_p g_p . dI_p in every channel (summed: unbiased where
channels mix, E[zeta_c zeta_c'] = delta(c, c')). The paper's independent sign per texel leaves
the other taps of a pixel in its estimate as noise the size of the signal; measured on the
bundled asset, that noise held the clean fit 35 dB below the exact gradient (docs/results).

Launch order per step and map: zero `accumulator` [mip.size // C] vec4 (rgb and an unused
fourth lane), scatter_sampled (dim = P), gather_sampled (dim = (M, max_m width_m * height_m)).
W_t comes from the texel estimator's first scatter (kernels/scatter.scatter_response +
gather_gradient: the same sums).

Why vec4: the scatter is bound by its atomics (8 taps x 3 channels per covered pixel, about
400 M a step at the paper's size: 3.9 ms on an H100, 9% of its bandwidth). Compute capability
9.0 adds one atomic add of a 16-byte float4; a texel's tap is then one atomic instead of three.
Older cards add the three channels one by one; the CPU backend adds them plainly, as Warp's own
atomic_add does there.
"""
import warp as wp

from .perturb import rademacher
from .scatter import _bilinear_taps, ancestor_step

wp.set_module_options({"enable_backward": False})


@wp.func_native("""
#if defined(__CUDA_ARCH__)
#if __CUDA_ARCH__ >= 900
    atomicAdd(reinterpret_cast<float4*>(&accumulator.data[index]), make_float4(value[0], value[1], value[2], 0.0f));
#else
    float* p = reinterpret_cast<float*>(&accumulator.data[index]);
    atomicAdd(p, value[0]);
    atomicAdd(p + 1, value[1]);
    atomicAdd(p + 2, value[2]);
#endif
#else
    float* p = reinterpret_cast<float*>(&accumulator.data[index]);
    p[0] += value[0];
    p[1] += value[1];
    p[2] += value[2];
#endif
""")
def _atomic_add_rgb(accumulator: wp.array(dtype=wp.vec4), index: int, value: wp.vec3): ...


@wp.func
def _add_bilinear(accumulator: wp.array(dtype=wp.vec4), base: int, w: int, h: int, u: float, v: float,
                  r: wp.vec3):
    """r times the bilinear weights of (u, v) into the four taps of a w x h level (wrapped; a
    1-wide level gets both weights on its one texel, as the engine's sampler reads it twice)."""
    x0, x1, tx = _bilinear_taps(u, w)
    y0, y1, ty = _bilinear_taps(v, h)
    w00 = (1.0 - tx) * (1.0 - ty)
    w10 = tx * (1.0 - ty)
    w01 = (1.0 - tx) * ty
    w11 = tx * ty
    if w00 > 0.0:
        _atomic_add_rgb(accumulator, base + y0 * w + x0, r * w00)
    if w10 > 0.0:
        _atomic_add_rgb(accumulator, base + y0 * w + x1, r * w10)
    if w01 > 0.0:
        _atomic_add_rgb(accumulator, base + y1 * w + x0, r * w01)
    if w11 > 0.0:
        _atomic_add_rgb(accumulator, base + y1 * w + x1, r * w11)


@wp.kernel(enable_backward=False)
def scatter_sampled(
    response: wp.array(dtype=wp.vec3),  # [P] r_p from kernels/loss (0 where the weight is 0)
    material: wp.array(dtype=wp.int32),  # [P] -1 = background
    uv: wp.array(dtype=wp.vec2),  # [P]
    lod: wp.array(dtype=float),  # [P] the level of detail the engine's sampler used (UVMap.lod)
    level_offset: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS] floats (MipLayout)
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),  # [M] 0 = no such map
    channels: int,
    absolute: int,  # 1: scatter |r_p| (per channel) instead, the spread of the texels' evidence
    accumulator: wp.array(dtype=wp.vec4),  # [mip.size // C] out (rgb; .w unused), accumulated: zero it first
):
    """S_p^T r_p on the pyramid: (1 - f) times the bilinear weights at level l = floor(lambda),
    f times those at l + 1, exactly the engine's trilinear read. Launch dim = P."""
    p = wp.tid()
    m = material[p]
    if m < 0:
        return
    n_levels = levels[m]
    if n_levels == 0:
        return
    r = response[p]
    if r[0] == 0.0 and r[1] == 0.0 and r[2] == 0.0:
        return
    if absolute != 0:
        r = wp.vec3(wp.abs(r[0]), wp.abs(r[1]), wp.abs(r[2]))
    lam = wp.clamp(lod[p], 0.0, float(n_levels - 1))
    lv = int(wp.floor(lam))
    f = lam - float(lv)
    q = uv[p]
    u = q[0] - wp.floor(q[0])
    v = q[1] - wp.floor(q[1])
    _add_bilinear(accumulator, level_offset[m, lv] // channels, level_width[m, lv], level_height[m, lv], u, v,
                  r * (1.0 - f))
    if f > 0.0:
        _add_bilinear(accumulator, level_offset[m, lv + 1] // channels, level_width[m, lv + 1],
                      level_height[m, lv + 1], u, v, r * f)


@wp.kernel(enable_backward=False)
def gather_sampled(
    accumulator: wp.array(dtype=wp.vec4),  # [mip.size // C] from scatter_sampled
    texel_weight_sum: wp.array(dtype=float),  # [layout.size // C] W_t (kernels/scatter.gather_gradient)
    seed: int,
    step: int,
    map_id: int,
    level_offset: wp.array2d(dtype=wp.int32),
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),
    channels: int,  # 1..3
    min_weight: float,  # normalize by max(W_t, min_weight); W_t = 0 gives 0
    grad: wp.array(dtype=float),  # [layout.size] out, MapLayout order
):
    """The box filter's transpose, in gather form: each level-0 texel adds its ancestors' sums
    times D^l[anc_l(t), t] (the walk and the odd-size rule of kernels/scatter.gather_gradient),
    then times zeta_c, over W_t. Launch dim = (M, max_m width_m * height_m)."""
    m, i = wp.tid()
    n_levels = levels[m]
    if n_levels == 0:
        return
    w0 = level_width[m, 0]
    if i >= w0 * level_height[m, 0]:
        return
    off0 = level_offset[m, 0]
    k0 = off0 // channels + i
    acc = accumulator[k0]
    x = i % w0
    y = i // w0
    box = float(1.0)
    for lv in range(1, n_levels):
        x, y, box, k = ancestor_step(level_offset, level_width, level_height, m, lv, x, y, box, channels)
        if k < 0:
            break
        acc = acc + accumulator[k] * box
    wsum = texel_weight_sum[k0]
    scale = float(0.0)
    if wsum > 0.0:
        scale = 1.0 / wp.max(wsum, min_weight)
    for c in range(channels):
        grad[off0 + i * channels + c] = acc[c] * scale * rademacher(seed, step, map_id, c)
