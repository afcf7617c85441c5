"""numpy references of kernels/colour.py and of the per-view colour fit (warptex/colour.py)."""
from __future__ import annotations

import numpy as np


def colour_moments(target, image, weight, log_variance, log_scale, use_uncertainty, views, only=None):
    """[V, 23] float64: X's upper triangle (10), Y (12), then sum w ||i||^2, as the kernel's layout; pixel weights
    w / (1 + ||t - i||^2 / c_v^2) with log c_v^2 = log_scale[v], and / sigma^2 with the uncertainty;
    only: [P] bools, the pixels summed (the kernel's clipped_moments: the clipped ones); None: all."""
    w = np.asarray(weight, np.float64)
    if only is not None:
        w = np.where(np.asarray(only, bool), w, 0.0)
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


def clipped_moments(target, image, weight, log_variance, log_scale, use_uncertainty, views, clipped):
    """[V, 25] float64, the kernel's clipped_moments: colour_moments of the pixels with a clipped
    channel, then the pixel weights (before the uncertainty and the Cauchy factor) of those and
    of all pixels."""
    only = np.asarray(clipped) != 0
    w = np.asarray(weight, np.float64).reshape(views, -1)
    weights = np.stack([(w * only.reshape(views, -1)).sum(1), w.sum(1)], 1)
    return np.concatenate([colour_moments(target, image, weight, log_variance, log_scale, use_uncertainty, views, only),
                           weights], 1)


def apply_colour_transform(target, transforms, views):
    t = np.asarray(target, np.float64).reshape(views, -1, 3)
    m = np.asarray(transforms, np.float64).reshape(views, 3, 4)
    return (np.einsum("vrc,vpc->vpr", m[:, :, :3], t) + m[:, None, :, 3]).reshape(-1, 3)


def clipped_flags(target, clip_low, clip_high):
    """[P] int: bit c where channel c of the (warped, unmapped) target is <= clip_low, bit 3 + c
    where it is >= clip_high (kernels/deformation.warp_targets)."""
    t = np.asarray(target, np.float64)
    low = (t <= clip_low).astype(int)
    high = ((t >= clip_high) & (t > clip_low)).astype(int)
    return (low * (1 << np.arange(3))).sum(1) + (high * (8 << np.arange(3))).sum(1)


def censored_error(error, bits, transforms, views, use_colour):
    """[P, 3] float64 (kernels/colour.censored_error): per clipped channel c in turn, the error
    e moved to e - max(0, e.d / d.d) d, d = -+A_v[:, c] (the identity's column without colour maps)."""
    e = np.array(error, np.float64)
    bits = np.asarray(bits, int)
    m = np.asarray(transforms, np.float64).reshape(views, 3, 4)
    per_view = len(e) // views
    for p in range(len(e)):
        for c in range(3):
            sign = -1.0 if bits[p] >> c & 1 else 1.0 if bits[p] >> (3 + c) & 1 else 0.0
            if sign == 0.0:
                continue
            d = sign * (m[p // per_view, :, c] if use_colour else np.eye(3)[c])
            dd = d @ d
            if dd > 0:
                e[p] = e[p] - max(0.0, e[p] @ d / dd) * d
    return e
