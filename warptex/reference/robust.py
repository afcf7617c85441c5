"""numpy reference of kernels/robust.py (the robust photometric loss)."""
import numpy as np

YCOCG = np.array([[0.25, 0.5, 0.25], [0.5, 0.0, -0.5], [-0.25, 0.5, -0.25]], np.float64)


def weighted_sq_norm(e, w, ycocg):
    q = e @ YCOCG.T if ycocg else e
    return (q * q * np.asarray(w)).sum(-1)


def weighted_sq_norm_grad(e, w, ycocg):
    if ycocg:
        return (2.0 * np.asarray(w) * (e @ YCOCG.T)) @ YCOCG
    return 2.0 * np.asarray(w) * e


def robust_loss(e, s, w, ycocg, use_uncertainty, eps_stab):
    n = weighted_sq_norm(e, w, ycocg)
    return n / (2.0 * np.exp(s) + eps_stab) + 0.5 * s if use_uncertainty else n


def robust_loss_grad_e(e, s, w, ycocg, use_uncertainty, eps_stab):
    g = weighted_sq_norm_grad(e, w, ycocg)
    return g / (2.0 * np.exp(s) + eps_stab)[..., None] if use_uncertainty else g


def robust_loss_grad_s(e, s, w, ycocg, eps_stab):
    sigma2 = np.exp(s)
    d = 2.0 * sigma2 + eps_stab
    return 0.5 - 2.0 * sigma2 * weighted_sq_norm(e, w, ycocg) / (d * d)
