"""The uncertainty's trust in each pixel, as the two responses whose texel scatters give each
texel's trust (warptex/untrusted.py): numerator w_p u_p and denominator w_p, as vec3 for the
sampled scatter (kernels/sampled.py), one at a time."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def pixel_trust(
    log_variance: wp.array(dtype=float),  # [P] s = log sigma^2
    s_reference: wp.array(dtype=float),  # [V] log of the view's inlier level (estimator.PixelLoss)
    squared_error: wp.array(dtype=float),  # [P] ||e_p||^2 now, against the warped target
    e_reference: wp.array(dtype=float),  # [V] log of the view's inlier level of those errors
    weight: wp.array(dtype=float),  # [P] pixel weight (warped target mask x coverage)
    level: float,  # squared error at or below which a pixel is trusted whatever its sigma (> 0)
    pixels_per_view: int,
    which: int,  # 0: the numerator w_p u_p, 1: the denominator w_p
    field: wp.array(dtype=wp.vec3),  # [P] out: that field in each channel
):
    """u_p = max(min(1, exp(s_ref_v - s_p)), min(1, exp(e_ref_v) / e_p^2), min(1, level / e_p^2)):
    the inlier weight the texture sees (kernels/loss.pixel_loss_update, relative weights), or the
    same weight of the pixel's error now against its view's errors, or 1 wherever that error is
    within `level`, whichever trusts the pixel most. A pixel the texture now agrees with is no
    outlier, whatever its sigma says: sigmas follow a falling error at most uncertainty_lr per
    step, so after a short run, or at the paper's 3e-3, they still hold the start's errors.
    One field a launch, so that the fill holds one vec3 per pixel at a time, not two (0.45 GB at
    36 x 1024^2). dim = P."""
    p = wp.tid()
    s = log_variance[p]
    v = p // pixels_per_view
    relative = wp.min(1.0, wp.exp(s_reference[v] - s))
    e2 = squared_error[p]
    absolute = float(1.0)
    now = float(1.0)
    if e2 > level:
        absolute = level / e2
        now = wp.min(1.0, wp.exp(e_reference[v]) / e2)
    u = wp.max(relative, wp.max(now, absolute))
    w = weight[p]
    if which == 0:
        w = w * u
    field[p] = wp.vec3(w, w, w)


@wp.kernel(enable_backward=False)
def pixel_residual(
    image: wp.array(dtype=wp.vec4),  # [P] the render (rgb used)
    target: wp.array(dtype=wp.vec3),  # [P] the warped, colour-mapped target
    weight: wp.array(dtype=float),  # [P] pixel weight
    residual: wp.array(dtype=wp.vec3),  # [P] out: w_p (I_p - T_p)
    residual_abs: wp.array(dtype=wp.vec3),  # [P] out: w_p |I_p - T_p| per channel
):
    """The two responses whose texel scatters give each texel's agreement, |sum_p S e_p| /
    sum_p S |e_p| per channel (warptex/untrusted.py): near 1 where every pixel that sees the texel
    says it is off the same way (detail not fitted yet), lower where they disagree (an outlier
    against the others). dim = P."""
    p = wp.tid()
    c = image[p]
    t = target[p]
    w = weight[p]
    e = wp.vec3(c[0] - t[0], c[1] - t[1], c[2] - t[2]) * w
    residual[p] = e
    residual_abs[p] = wp.vec3(wp.abs(e[0]), wp.abs(e[1]), wp.abs(e[2]))
