"""numpy references of kernels/colour.py and of the per-view colour fit (warptex/colour.py)."""
from __future__ import annotations

import numpy as np


def colour_moments(target, image, weight, log_variance, log_scale, use_uncertainty, views):
    """[V, 23] float64: X's upper triangle (10), Y (12), then sum w ||i||^2, as the kernel's layout; pixel weights
    w / (1 + ||t - i||^2 / c_v^2) with log c_v^2 = log_scale[v], and / sigma^2 with the uncertainty."""
    w = np.asarray(weight, np.float64)
    if use_uncertainty:
        w = w * np.exp(-np.asarray(log_variance, np.float64))
    r2 = ((np.asarray(image, np.float64)[:, :3] - np.asarray(target, np.float64)) ** 2).sum(1)
    c2 = np.repeat(np.exp(np.asarray(log_scale, np.float64)), len(w) // views)
    w = w / (1.0 + r2 / c2)
    x = np.concatenate([np.asarray(target, np.float64), np.ones((len(w), 1))], 1).reshape(views, -1, 4)
    i = np.asarray(image, np.float64)[:, :3].reshape(views, -1, 3)
    w = w.reshape(views, -1)
    xx = np.einsum("vp,vpa,vpb->vab", w, x, x)
    xy = np.einsum("vp,vpa,vpb->vab", w, x, i)
    upper = np.stack([xx[:, r, c] for r in range(4) for c in range(r, 4)], 1)
    ii = np.einsum("vp,vpc->v", w, i * i)[:, None]
    return np.concatenate([upper, xy.reshape(views, 12), ii], 1)


def apply_colour_transform(target, transforms, views):
    t = np.asarray(target, np.float64).reshape(views, -1, 3)
    m = np.asarray(transforms, np.float64).reshape(views, 3, 4)
    return (np.einsum("vrc,vpc->vpr", m[:, :, :3], t) + m[:, None, :, 3]).reshape(-1, 3)
