"""Per-pixel robust loss and its finite-difference response along the texture perturbation
(docs/method.md, "Gradient estimation" step 3), all views of a step in one launch.

The loss is ours, so g_p = dL_p/dI_p is analytic; only the engine's response (I+ - I)/eps is a
finite difference. d_p = w_p g_p . (I+ - I)/eps is the directional derivative of w_p L_p along
Z, which kernels/scatter.py turns into a per-texel gradient.
"""
import warp as wp

from .colour import censored_error
from .robust import robust_loss, robust_loss_grad_e, robust_loss_grad_s, weighted_sq_norm, weighted_sq_norm_grad

wp.set_module_options({"enable_backward": False})


@wp.func
def pixel_error(image: wp.array(dtype=wp.vec4), target: wp.array(dtype=wp.vec3), log_variance: wp.array(dtype=float),
                p: int, use_uncertainty: int):
    """(rendered rgb, error e = rgb - target, log-variance s; 0 without uncertainty) at pixel p."""
    i = image[p]
    rgb = wp.vec3(i[0], i[1], i[2])
    s = float(0.0)
    if use_uncertainty != 0:
        s = log_variance[p]
    return rgb, rgb - target[p], s


@wp.func
def fd_difference(image_plus: wp.array(dtype=wp.vec4), image_minus: wp.array(dtype=wp.vec4), p: int, rgb: wp.vec3,
                  eps: float, central: int) -> wp.vec3:
    """dI_p: the engine's finite-difference response at pixel p (image_minus is read only for
    the central difference)."""
    ip = image_plus[p]
    if central != 0:
        im = image_minus[p]
        return (wp.vec3(ip[0], ip[1], ip[2]) - wp.vec3(im[0], im[1], im[2])) / (2.0 * eps)
    return (wp.vec3(ip[0], ip[1], ip[2]) - rgb) / eps


@wp.func
def fd_response(image_plus: wp.array(dtype=wp.vec4), image_minus: wp.array(dtype=wp.vec4), p: int, rgb: wp.vec3,
                g: wp.vec3, eps: float, central: int) -> float:
    """g . dI_p: the loss gradient along the engine's finite-difference response at pixel p."""
    return wp.dot(g, fd_difference(image_plus, image_minus, p, rgb, eps, central))


@wp.kernel(enable_backward=False)
def pixel_loss(
    image: wp.array(dtype=wp.vec4),  # [P] render at T: rgb (+ coverage in w, unused here)
    image_plus: wp.array(dtype=wp.vec4),  # [P] render at T + eps Z
    image_minus: wp.array(dtype=wp.vec4),  # [P] render at T - eps Z (read only when central = 1)
    target: wp.array(dtype=wp.vec3),  # [P] warped target W(I_tgt, G)
    target_weight: wp.array(dtype=float),  # [P] mask * coverage; 0 = pixel counts nothing
    log_variance: wp.array(dtype=float),  # [P] s = log sigma^2 (read only when use_uncertainty = 1)
    colour_weights: wp.vec3,  # (w_Y, w_Co, w_Cg) or per-RGB weights
    ycocg: int,  # 1: Phi = RGB -> YCoCg
    use_uncertainty: int,  # 0: plain weighted L2
    eps_stab: float,
    eps: float,  # the perturbation size used for image_plus / image_minus
    central: int,  # 1: (I+ - I-) / (2 eps), else (I+ - I) / eps
    loss: wp.array(dtype=float),  # [P] out: w * L_p
    response: wp.array(dtype=float),  # [P] out: d_p = w * g_p . dI_p (directional derivative)
    grad_log_variance: wp.array(dtype=float),  # [P] out: w * dL_p/ds_p (0 when use_uncertainty = 0)
):
    """Launch dim = P = V*H*W. Coverage enters only through target_weight (the caller folds the
    engine's coverage into it), so I.w is ignored and coverage is not counted twice."""
    p = wp.tid()
    w = target_weight[p]
    if w == 0.0:
        # Background and masked pixels must not touch the texture nor the uncertainty map.
        loss[p] = 0.0
        response[p] = 0.0
        grad_log_variance[p] = 0.0
        return
    rgb, e, s = pixel_error(image, target, log_variance, p, use_uncertainty)
    g = robust_loss_grad_e(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    loss[p] = w * robust_loss(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    response[p] = w * fd_response(image_plus, image_minus, p, rgb, g, eps, central)
    if use_uncertainty != 0:
        grad_log_variance[p] = w * robust_loss_grad_s(e, s, colour_weights, ycocg, eps_stab)
    else:
        grad_log_variance[p] = 0.0


@wp.kernel(enable_backward=False)
def pixel_loss_update(
    image: wp.array(dtype=wp.vec4),  # [P] as pixel_loss
    image_plus: wp.array(dtype=wp.vec4),
    image_minus: wp.array(dtype=wp.vec4),
    target: wp.array(dtype=wp.vec3),
    target_weight: wp.array(dtype=float),
    log_variance: wp.array(dtype=float),  # [P] s, updated in place when update = 1
    s_m: wp.array(dtype=float),  # [P] Adam first moment of s, updated in place
    s_v: wp.array(dtype=float),  # [P] Adam second moment of s, updated in place
    colour_weights: wp.vec3,
    ycocg: int,
    use_uncertainty: int,
    eps_stab: float,
    eps: float,
    central: int,
    update: int,  # 1: one Adam step on s with the gradient w * dL/ds (needs use_uncertainty = 1)
    lr: float,
    beta1: float,
    beta2: float,
    adam_eps: float,
    bias1: float,  # 1 - beta1^t (kernels/adam.adam_step's bias correction, t = 1-based step)
    bias2: float,  # 1 - beta2^t
    want_loss: int,  # 0: `loss` is not written (it is only read on logged steps)
    s_reference: wp.array(dtype=float),  # [V] per view: log of the squared error an inlier may have
    pixels_per_view: int,  # H*W
    relative: int,  # 1 (with uncertainty): texture weights min(1, exp(s_reference[v] - s)) on the L2 gradient
    channel_response: int,  # 0: d_p into `response`; 1: w g_c dI_c per channel, 2: d_p in all three, into `response3`
    clipped: wp.array(dtype=wp.uint8),  # [P] the target's clipped channels (kernels/deformation.warp_targets), read if censor
    transforms: wp.array(dtype=float),  # [V*12] the views' colour maps (kernels/colour.py), read if censor and use_colour
    use_colour: int,
    censor: int,  # 1: the error against clipped channels is one-sided (kernels/colour.censored_error)
    loss: wp.array(dtype=float),  # [P] out: w * L_p (when want_loss = 1)
    response: wp.array(dtype=float),  # [P] out: d_p (channel_response = 0)
    response3: wp.array(dtype=wp.vec3),  # [P] out: r_p for the sampled estimator (kernels/sampled.py)
):
    """pixel_loss fused with the uncertainty's Adam step (kernels/adam.adam_step on s with the
    gradient pixel_loss writes to grad_log_variance), one pass over the pixels instead of three.
    The loss and the response use s before the update. Pixels of weight 0 keep s and its moments
    as they are (their gradient is 0; with Adam that only differs from a dense step where a pixel
    once had weight and lost it, where s no longer counts)."""
    p = wp.tid()
    w = target_weight[p]
    if w == 0.0:
        if want_loss != 0:
            loss[p] = 0.0
        if channel_response == 0:
            response[p] = 0.0
        else:
            response3[p] = wp.vec3(0.0)
        return
    rgb, e, s = pixel_error(image, target, log_variance, p, use_uncertainty)
    if censor != 0:
        e = censored_error(e, int(clipped[p]), transforms, p // pixels_per_view, use_colour)
    g = robust_loss_grad_e(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    if relative != 0 and use_uncertainty != 0:
        # The learned sigma as a weight relative to the view's inlier level, capped at 1: outliers
        # (sigma^2 far above it) lose weight as in the paper's loss, but pixels fitted better than
        # an inlier need be do not take all the weight, and the weights keep no overall 1 / sigma^2
        # scale, which moves as the sigmas adapt and leaves Adam's moments stale.
        g = weighted_sq_norm_grad(e, colour_weights, ycocg) * wp.min(1.0, wp.exp(s_reference[p // pixels_per_view] - s))
    if want_loss != 0:
        loss[p] = w * robust_loss(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    if channel_response == 0:
        response[p] = w * fd_response(image_plus, image_minus, p, rgb, g, eps, central)
    else:
        di = fd_difference(image_plus, image_minus, p, rgb, eps, central)
        if channel_response == 1:
            response3[p] = w * wp.cw_mul(g, di)
        else:
            d = w * wp.dot(g, di)
            response3[p] = wp.vec3(d, d, d)
    if update != 0 and use_uncertainty != 0:
        gs = w * robust_loss_grad_s(e, s, colour_weights, ycocg, eps_stab)
        mi = beta1 * s_m[p] + (1.0 - beta1) * gs
        vi = beta2 * s_v[p] + (1.0 - beta2) * gs * gs
        s_m[p] = mi
        s_v[p] = vi
        log_variance[p] = s - lr * (mi / bias1) / (wp.sqrt(vi / bias2) + adam_eps)


@wp.kernel(enable_backward=False)
def view_sums(
    loss: wp.array(dtype=float),  # [P] w * L_p from pixel_loss
    target_weight: wp.array(dtype=float),  # [P]
    pixels_per_view: int,  # H*W
    threads_per_view: int,  # T, e.g. 1024
    view_loss: wp.array(dtype=float),  # [V] out, accumulated: zero it first
    view_weight: wp.array(dtype=float),  # [V] out, accumulated: zero it first
):
    """Per view: sum of w*L_p and of w (mean loss = view_loss / view_weight).

    Launch dim = V * T. Thread j of view v sums pixels j, j + T, j + 2T, ... of its view (adjacent
    threads read adjacent pixels), then does one atomic per output: V*T atomics instead of P
    keeps contention on the V addresses low.
    """
    tid = wp.tid()
    v = tid // threads_per_view
    j = tid - v * threads_per_view
    base = v * pixels_per_view
    acc_l = float(0.0)
    acc_w = float(0.0)
    k = j
    while k < pixels_per_view:
        acc_l += loss[base + k]
        acc_w += target_weight[base + k]
        k += threads_per_view
    wp.atomic_add(view_loss, v, acc_l)
    wp.atomic_add(view_weight, v, acc_w)


HISTOGRAM_BINS = wp.constant(96)
HISTOGRAM_LOW = wp.constant(-48.0)  # log2 of the smallest squared error binned (bins of 0.5 log2 units up to 0)


@wp.kernel(enable_backward=False)
def view_error_histogram(
    image: wp.array(dtype=wp.vec4),  # [P] rendering
    target: wp.array(dtype=wp.vec3),  # [P] warped target
    target_weight: wp.array(dtype=float),  # [P]
    colour_weights: wp.vec3,
    ycocg: int,
    pixels_per_view: int,
    log_variance: wp.array(dtype=float),  # [P] s (read only when of_variance = 1)
    of_variance: int,  # 1: bin sigma^2 = exp(s) instead of the squared error
    copies: int,  # histograms per view, summed by the caller
    histogram: wp.array(dtype=wp.int32),  # [V*copies*HISTOGRAM_BINS] out, accumulated: zero it first
):
    """dim = P. Per view, a histogram of log2 ||Phi e||_w^2 (or of log2 sigma^2) over the pixels
    of nonzero weight, in HISTOGRAM_BINS bins of 0.5 from HISTOGRAM_LOW (clamped at both ends):
    the view's median comes from it (a robust scale: up to half the pixels can be outliers).
    Pixel p counts in copy p % copies of its view's histogram ([V, copies, bins]): the errors of
    a view fall in a few bins, and a million atomics on one address serialize (one histogram per
    view: 7.3 ms a launch at 36 x 1024^2 on an H100)."""
    p = wp.tid()
    if target_weight[p] <= 0.0:
        return
    l2 = float(0.0)
    if of_variance != 0:
        l2 = log_variance[p] * 1.4426950408889634  # log2 e
    else:
        i = image[p]
        e = wp.vec3(i[0], i[1], i[2]) - target[p]
        l2 = wp.log2(wp.max(weighted_sq_norm(e, colour_weights, ycocg), 1e-30))
    b = wp.clamp(int(wp.floor((l2 - HISTOGRAM_LOW) * 2.0)), 0, HISTOGRAM_BINS - 1)
    wp.atomic_add(histogram, ((p // pixels_per_view) * copies + p % copies) * HISTOGRAM_BINS + b, 1)


@wp.kernel(enable_backward=False)
def pixel_log_variance(
    image: wp.array(dtype=wp.vec4),  # [P] the first render
    target: wp.array(dtype=wp.vec3),  # [P] warped target
    colour_weights: wp.vec3,
    ycocg: int,
    view_floor: wp.array(dtype=float),  # [V] the view's median ||Phi e||_w^2
    pixels_per_view: int,
    log_variance: wp.array(dtype=float),  # [P] out: s = log(||Phi e_p||_w^2 + floor_v)
):
    """The uncertainty's start per pixel: sigma_p^2 = the pixel's own squared error plus its
    view's median, so a pixel that already disagrees with the start by far more than its view
    does (a hallucinated box over a good start) has lost its weight from the first step, while
    pixels near the median start alike. dim = P."""
    p = wp.tid()
    i = image[p]
    e = wp.vec3(i[0], i[1], i[2]) - target[p]
    log_variance[p] = wp.log(weighted_sq_norm(e, colour_weights, ycocg) + view_floor[p // pixels_per_view] + 1.0e-12)
