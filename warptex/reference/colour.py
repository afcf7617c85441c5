"""numpy references of kernels/colour.py and of the per-view colour fit (warptex/colour.py)."""
from __future__ import annotations

import numpy as np


def colour_moments(target, image, weight, log_variance, use_uncertainty, views):
    """[V, 22] float64: X's upper triangle (10) then Y (12), as the kernel's layout."""
    w = np.asarray(weight, np.float64)
    if use_uncertainty:
        w = w * np.exp(-np.asarray(log_variance, np.float64))
    x = np.concatenate([np.asarray(target, np.float64), np.ones((len(w), 1))], 1).reshape(views, -1, 4)
    i = np.asarray(image, np.float64)[:, :3].reshape(views, -1, 3)
    w = w.reshape(views, -1)
    xx = np.einsum("vp,vpa,vpb->vab", w, x, x)
    xy = np.einsum("vp,vpa,vpb->vab", w, x, i)
    upper = np.stack([xx[:, r, c] for r in range(4) for c in range(r, 4)], 1)
    return np.concatenate([upper, xy.reshape(views, 12)], 1)


def apply_colour_transform(target, transforms, views):
    t = np.asarray(target, np.float64).reshape(views, -1, 3)
    m = np.asarray(transforms, np.float64).reshape(views, 3, 4)
    return (np.einsum("vrc,vpc->vpr", m[:, :, :3], t) + m[:, None, :, 3]).reshape(-1, 3)
