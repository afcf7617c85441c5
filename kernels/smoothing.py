"""Coarse-to-fine texture steps: a Gaussian blur of a map's texel gradient in texture space,
restricted to the texels the views see (OptimizeConfig.texture_gradient_blur, docs/method.md
"Coarse-to-fine texture steps").

The blur is a normalized convolution over the seen texels: with s_t = 1 where W_t > 0 (the
estimator's texel weights) and 0 elsewhere,
    out_t = s_t * (G * (g s))_t / (G * s)_t,
G the separable Gaussian of `sigma` texels (wrap addressing, as the sampler's), applied along x
then along y to the numerator and the denominator alike. So a texel no view sees gets 0 and keeps
its start value, and a seen texel at an island's edge is not dimmed by the unseen ones beside it.

Launch per axis: dim = (M, max_m width_m * height_m), the gather's (kernels/sampled.py). Pass 1
(`first` = 1) reads the gradient and W_t and writes the x-blurred numerator and denominator;
pass 2 (`last` = 1) reads those, blurs along y and writes the finished gradient.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def blur_axis_masked(
    numerator: wp.array(dtype=float),  # [layout.size] the gradient (first = 1) or pass 1's numerator
    denominator: wp.array(dtype=float),  # [layout.size // C] pass 1's denominator (read when first = 0)
    texel_weight: wp.array(dtype=float),  # [layout.size // C] W_t; seen = W_t > 0
    level_offset: wp.array2d(dtype=wp.int32),  # [M, MAX_MIP_LEVELS] (MipTables; level 0 = the map's layout)
    level_width: wp.array2d(dtype=wp.int32),
    level_height: wp.array2d(dtype=wp.int32),
    levels: wp.array(dtype=wp.int32),  # [M] 0 = no such map
    channels: int,  # 1..3
    axis: int,  # 0: along x (rows), 1: along y (columns)
    sigma: float,  # texels
    radius: int,  # taps -radius..radius
    first: int,  # 1: weigh the gradient by seen, the denominator is seen
    last: int,  # 1: write numerator / denominator times seen into `out_numerator`
    out_numerator: wp.array(dtype=float),  # [layout.size]
    out_denominator: wp.array(dtype=float),  # [layout.size // C] (not written when last = 1)
):
    m, i = wp.tid()
    if levels[m] == 0:
        return
    w = level_width[m, 0]
    h = level_height[m, 0]
    if i >= w * h:
        return
    base = level_offset[m, 0] // channels  # texel index of (0, 0)
    x = i % w
    y = i // w
    inv = 1.0 / (2.0 * sigma * sigma)
    n = wp.vec3(0.0)
    d = float(0.0)
    for k in range(-radius, radius + 1):
        xx = x
        yy = y
        if axis == 0:
            xx = ((x + k) % w + w) % w
        else:
            yy = ((y + k) % h + h) % h
        t = base + yy * w + xx
        g = wp.exp(-float(k * k) * inv)
        s = float(0.0)
        if first != 0:
            if texel_weight[t] > 0.0:
                s = 1.0
        else:
            s = denominator[t]
        d += g * s
        for c in range(channels):
            v = numerator[t * channels + c]
            if first != 0:
                v = v * s
            n[c] = n[c] + g * v
    t0 = base + i
    if last != 0:
        scale = float(0.0)
        if texel_weight[t0] > 0.0 and d > 0.0:
            scale = 1.0 / d
        for c in range(channels):
            out_numerator[t0 * channels + c] = n[c] * scale
    else:
        for c in range(channels):
            out_numerator[t0 * channels + c] = n[c]
        out_denominator[t0] = d
