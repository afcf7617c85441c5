"""The untrusted fill's mask on the device (warptex/untrusted.py): each texel's trust from the
sampled scatters of the pixels' trust, the texels both untrusted and settled, and the opening
that keeps their compact patches. Read back, these were ~0.5 GB of float64 host work at a 2048^2
map (docs/results/session30/); now only a byte per texel comes back."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def accumulate_trust(
    numerator: wp.array(dtype=float),  # [n * C] sum_p S a_p per element (estimator.texel_sums), channel 0 used
    denominator: wp.array(dtype=float),  # [n * C] sum_p S b_p
    texel_weight: wp.array(dtype=float),  # [n] W_t of the batch's first texture gradient
    min_weight: float,
    channels: int,
    trust_sum: wp.array(dtype=float),  # [n] in/out: sum over batches of ratio x weight
    trust_weight: wp.array(dtype=float),  # [n] in/out: sum over batches of weight
):
    """One view batch's share of each texel's trust: ratio = a / b and weight = |b| max(W_t,
    min_weight) where b != 0 (estimator.texel_ratio), summed over batches as untrusted.texel_mean
    does. dim = n."""
    i = wp.tid()
    b = denominator[i * channels]
    if b != 0.0:
        w = wp.abs(b) * wp.max(texel_weight[i], min_weight)
        trust_sum[i] = trust_sum[i] + numerator[i * channels] / b * w
        trust_weight[i] = trust_weight[i] + w


@wp.kernel(enable_backward=False)
def untrusted_texels(
    trust_sum: wp.array(dtype=float),  # [n] accumulate_trust's
    trust_weight: wp.array(dtype=float),  # [n]
    threshold: float,  # config.untrusted_fill
    eligible: wp.array(dtype=wp.uint8),  # [n] 0 where another test keeps the texel (agreement); read if use_eligible
    use_eligible: int,
    m: wp.array(dtype=float),  # [n * C] the map's Adam first moment
    v: wp.array(dtype=float),  # [n * C] second moment
    param: wp.array(dtype=float),  # [n * C] the map
    bias1: float,  # 1 - beta1^t
    bias2: float,  # 1 - beta2^t
    eps: float,
    lo: float,  # the Adam clamp (lo > hi: none)
    hi: float,
    pull_bound: float,  # config.untrusted_pull
    use_pull: int,  # 0: no bound (inf)
    channels: int,
    seen: wp.array(dtype=wp.uint8),  # [n] out: 1 where any pixel samples the texel
    untrusted: wp.array(dtype=wp.uint8),  # [n] out: 1 where seen, trust < threshold, eligible and settled
    count: wp.array(dtype=wp.int32),  # [1] in/out: untrusted texels
):
    """A texel is untrusted where its trust (trust_sum / trust_weight) is below `threshold`, and,
    with the bound, its largest channel's Adam pull |m_hat| / (sqrt(v_hat) + eps) is below
    `pull_bound` (adam.Adam.pull: 0 for an element its clamp holds against its step). dim = n."""
    i = wp.tid()
    w = trust_weight[i]
    seen[i] = wp.uint8(0)
    untrusted[i] = wp.uint8(0)
    if w > 0.0:
        seen[i] = wp.uint8(1)
        flag = trust_sum[i] / w < threshold
        if use_eligible != 0:
            if eligible[i] == wp.uint8(0):
                flag = False
        if flag and use_pull != 0:
            largest = float(0.0)
            for c in range(channels):
                e = i * channels + c
                mh = m[e] / bias1
                pull = wp.abs(mh) / (wp.sqrt(v[e] / bias2) + eps)
                if lo <= hi:
                    p = param[e]
                    if (p <= lo and mh > 0.0) or (p >= hi and mh < 0.0):
                        pull = 0.0  # the step is -m: the clamp holds it
                largest = wp.max(largest, pull)
            flag = largest < pull_bound
        if flag:
            untrusted[i] = wp.uint8(1)
            wp.atomic_add(count, 0, 1)


@wp.kernel(enable_backward=False)
def square_pass(
    src: wp.array(dtype=wp.uint8),  # [n] a mask in MapLayout texel order
    offset: int,  # the material's first texel
    width: int,
    height: int,
    erode: int,  # 1: erosion, 0: dilation
    dst: wp.array(dtype=wp.uint8),  # [n] out on the material's texels
):
    """Binary erosion (all 9 texels of the 3 x 3 square set, outside the map counting as unset:
    scipy.ndimage's binary_erosion, border 0) or dilation (any of them set, outside ignored:
    binary_dilation) of one material's mask. dim = (height, width)."""
    y, x = wp.tid()
    hits = int(0)
    for dy in range(-1, 2):
        for dx in range(-1, 2):
            yy = y + dy
            xx = x + dx
            if yy >= 0 and yy < height and xx >= 0 and xx < width:
                if src[offset + yy * width + xx] != wp.uint8(0):
                    hits = hits + 1
    out = wp.uint8(0)
    if (erode != 0 and hits == 9) or (erode == 0 and hits > 0):
        out = wp.uint8(1)
    dst[offset + y * width + x] = out
