"""Per-view colour transforms on the target side: the weighted moments a least-squares fit of a
linear or affine colour map (target -> render) needs; the maps are applied by
kernels/deformation.warp_targets. All views in one launch. Generative views disagree in exposure,
white balance and hue; one map per view in linear RGB absorbs that, so the texture does not
average the disagreement into a tint.

Layouts: per-pixel arrays are flat [P = V*H*W]; moments are [V*23] floats per view: the 10
unique entries of X = sum w x x^T (x = (t_r, t_g, t_b, 1)) in row-major upper-triangle order, the
12 entries of Y = sum w x I^T (row-major 4 x 3), then sum w ||I||^2 (for the fit's residual
energy). Transforms are [V*12] floats per view: the
3 x 4 matrix [A | c] row-major, t' = A t + c.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

MOMENTS = 23
CLIPPED_MOMENTS = 25
"""colour_moments' clipped part: the 23 moments of the clipped pixels, then their pixel weights and all pixels'."""
TRANSFORM = 12
mat43 = wp.types.matrix(shape=(4, 3), dtype=float)
CLIP_LOW = wp.constant(1e-4)
"""A target channel at or below this (linear) is clipped at black: 8-bit code 1 is 3e-4."""


@wp.func
def view_colour(transforms: wp.array(dtype=float), view: int, t: wp.vec3, affine: int) -> wp.vec3:
    """A_v t + c_v (affine = 1) or A_v t (affine = 0: maps a difference of colours)."""
    o = view * 12
    out = wp.vec3(0.0)
    for r in range(3):
        out[r] = transforms[o + r * 4] * t[0] + transforms[o + r * 4 + 1] * t[1] + transforms[o + r * 4 + 2] * t[2]
        if affine != 0:
            out[r] = out[r] + transforms[o + r * 4 + 3]
    return out


@wp.func
def censored_error(e: wp.vec3, bits: int, transforms: wp.array(dtype=float), view: int, use_colour: int) -> wp.vec3:
    """The error e = I - C_v(t) against the nearest target the clipped channels allow. A channel
    clipped low (bit c) only says that the true t_c is at most t_c, so C_v(t) may move along
    -A_v[:, c] (identity without a colour map), and along +A_v[:, c] when clipped high (bit 3 + c).
    Each such move is taken in turn as far as it brings the target nearer to the render I:
    clipped pixels pull the texture only where it is on the wrong side of the bound. Without it
    a view cast darker in hue clips 4-9% of its pixels at 0, and even exact colour maps leave
    their error in the texture (docs/method.md)."""
    out = e
    if bits == 0:
        return out
    o = view * 12
    for c in range(3):
        sign = float(0.0)
        if (bits >> c) & 1 != 0:
            sign = -1.0
        elif (bits >> (3 + c)) & 1 != 0:
            sign = 1.0
        if sign != 0.0:
            d = wp.vec3(0.0)
            if use_colour != 0:
                d = sign * wp.vec3(transforms[o + c], transforms[o + 4 + c], transforms[o + 8 + c])
            else:
                d[c] = sign
            dd = wp.dot(d, d)
            if dd > 0.0:
                out = out - wp.max(0.0, wp.dot(out, d) / dd) * d
    return out


@wp.kernel(enable_backward=False)
def colour_moments(
    target: wp.array(dtype=wp.vec3),  # [P] warped target, after its current colour transform
    image: wp.array(dtype=wp.vec4),  # [P] rendering (rgb)
    weight: wp.array(dtype=float),  # [P] pixel weight (mask * coverage)
    log_variance: wp.array(dtype=float),  # [P] s
    log_scale: wp.array(dtype=float),  # [V] log c_v^2: pixels weigh 1 / (1 + ||t - i||^2 / c_v^2) (Cauchy)
    use_uncertainty: int,  # 1: and by 1 / sigma^2
    pixels_per_view: int,
    threads_per_view: int,
    clipped: wp.array(dtype=wp.uint8),  # [P] the target's clipped channels (kernels/deformation.warp_targets), read if split_clipped
    split_clipped: int,  # 1: the pixels with a clipped channel are summed into clipped_moments too
    moments: wp.array(dtype=float),  # [V*23] out, accumulated: zero it first
    clipped_moments: wp.array(dtype=float),  # [V*25] out if split_clipped: the part of moments from clipped pixels, then the pixel weights (mask * coverage) of the clipped pixels and of all
):
    """dim = V * threads_per_view; thread j of view v sums pixels j, j + T, ... of its view, then
    adds its 23 partial sums with one atomic each (few atomics per address, as loss.view_sums).
    The clipped pixels' part is summed apart so that the caller can take it out of a view's fit
    where it weighs too much (ViewColourTransforms.refit): the moments of all pixels are the same
    sums, in the same order, whether or not it is asked for."""
    tid = wp.tid()
    v = tid // threads_per_view
    j = tid - v * threads_per_view
    base = v * pixels_per_view
    inv_c2 = wp.exp(-log_scale[v])
    xx = wp.mat44(0.0)
    xy = mat43()
    ii = float(0.0)
    cxx = wp.mat44(0.0)
    cxy = mat43()
    cii = float(0.0)
    cw = float(0.0)  # pixel weights before the uncertainty and the Cauchy factor: how much of the view is clipped
    aw = float(0.0)
    k = j
    while k < pixels_per_view:
        p = base + k
        w = weight[p]
        if w > 0.0:
            split = int(0)  # 1: this pixel is summed into clipped_moments too
            if split_clipped != 0:
                aw += w
                if clipped[p] != wp.uint8(0):
                    cw += w
                    split = 1
            if use_uncertainty != 0:
                w = w * wp.exp(-log_variance[p])
            t = target[p]
            x = wp.vec4(t[0], t[1], t[2], 1.0)
            i = image[p]
            r = wp.vec3(i[0], i[1], i[2]) - t
            w = w / (1.0 + wp.dot(r, r) * inv_c2)
            xx += wp.outer(x, x) * w
            xy += wp.outer(x, wp.vec3(i[0], i[1], i[2])) * w
            ii += (i[0] * i[0] + i[1] * i[1] + i[2] * i[2]) * w
            if split != 0:
                cxx += wp.outer(x, x) * w
                cxy += wp.outer(x, wp.vec3(i[0], i[1], i[2])) * w
                cii += (i[0] * i[0] + i[1] * i[1] + i[2] * i[2]) * w
        k += threads_per_view
    o = v * 23
    n = int(0)
    for r in range(4):
        for c in range(r, 4):
            wp.atomic_add(moments, o + n, xx[r, c])
            if split_clipped != 0:
                wp.atomic_add(clipped_moments, v * 25 + n, cxx[r, c])
            n += 1
    for r in range(4):
        for c in range(3):
            wp.atomic_add(moments, o + 10 + r * 3 + c, xy[r, c])
            if split_clipped != 0:
                wp.atomic_add(clipped_moments, v * 25 + 10 + r * 3 + c, cxy[r, c])
    wp.atomic_add(moments, o + 22, ii)
    if split_clipped != 0:
        oc = v * 25
        wp.atomic_add(clipped_moments, oc + 22, cii)
        wp.atomic_add(clipped_moments, oc + 23, cw)
        wp.atomic_add(clipped_moments, oc + 24, aw)
