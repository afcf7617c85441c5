"""The robust photometric loss of the paper (Eq. 4-5) as `@wp.func`s, shared by the texture
gradient (kernels/loss.py) and the deformation-grid gradient (kernels/deformation.py).

e = I - W(I_tgt, G), s = log sigma^2:
    L = ||Phi(e)||_w^2 / (2 sigma^2 + eps_stab) + s / 2      (use_uncertainty = 1)
    L = ||Phi(e)||_w^2                                        (use_uncertainty = 0: plain L2)
Phi is RGB -> YCoCg when ycocg = 1, identity otherwise; ||x||_w^2 = sum_c w_c x_c^2.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def to_ycocg(c: wp.vec3) -> wp.vec3:
    return wp.vec3(
        0.25 * c[0] + 0.5 * c[1] + 0.25 * c[2],
        0.5 * c[0] - 0.5 * c[2],
        -0.25 * c[0] + 0.5 * c[1] - 0.25 * c[2],
    )


@wp.func
def from_ycocg_transpose(y: wp.vec3) -> wp.vec3:
    """A^T y for the YCoCg matrix A: pulls a gradient in YCoCg back to RGB."""
    return wp.vec3(
        0.25 * y[0] + 0.5 * y[1] - 0.25 * y[2],
        0.5 * y[0] + 0.5 * y[2],
        0.25 * y[0] - 0.5 * y[1] - 0.25 * y[2],
    )


@wp.func
def weighted_sq_norm(e: wp.vec3, w: wp.vec3, ycocg: int) -> float:
    """||Phi(e)||_w^2."""
    q = e
    if ycocg != 0:
        q = to_ycocg(e)
    return w[0] * q[0] * q[0] + w[1] * q[1] * q[1] + w[2] * q[2] * q[2]


@wp.func
def weighted_sq_norm_grad(e: wp.vec3, w: wp.vec3, ycocg: int) -> wp.vec3:
    """d ||Phi(e)||_w^2 / d e = 2 A^T W A e."""
    if ycocg != 0:
        q = to_ycocg(e)
        return from_ycocg_transpose(wp.vec3(2.0 * w[0] * q[0], 2.0 * w[1] * q[1], 2.0 * w[2] * q[2]))
    return wp.vec3(2.0 * w[0] * e[0], 2.0 * w[1] * e[1], 2.0 * w[2] * e[2])


@wp.func
def robust_loss(e: wp.vec3, s: float, w: wp.vec3, ycocg: int, use_uncertainty: int, eps_stab: float) -> float:
    n = weighted_sq_norm(e, w, ycocg)
    if use_uncertainty == 0:
        return n
    return n / (2.0 * wp.exp(s) + eps_stab) + 0.5 * s


@wp.func
def robust_loss_grad_e(e: wp.vec3, s: float, w: wp.vec3, ycocg: int, use_uncertainty: int, eps_stab: float) -> wp.vec3:
    """dL/de (= dL/dI, since e = I - target)."""
    g = weighted_sq_norm_grad(e, w, ycocg)
    if use_uncertainty == 0:
        return g
    return g / (2.0 * wp.exp(s) + eps_stab)


@wp.func
def robust_loss_grad_s(e: wp.vec3, s: float, w: wp.vec3, ycocg: int, eps_stab: float) -> float:
    """dL/ds = 1/2 - 2 sigma^2 ||Phi(e)||_w^2 / (2 sigma^2 + eps_stab)^2."""
    sigma2 = wp.exp(s)
    d = 2.0 * sigma2 + eps_stab
    return 0.5 - 2.0 * sigma2 * weighted_sq_norm(e, w, ycocg) / (d * d)
