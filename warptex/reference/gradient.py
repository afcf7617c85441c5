"""numpy references of the texture-gradient kernels: kernels/perturb.py, kernels/loss.py,
kernels/scatter.py and kernels/adam.py. Written for clarity on tiny sizes (dense matrices, loops),
not speed; the scatter goes through explicit mip matrices rather than the kernel's ancestor walk.
"""
from __future__ import annotations

import numpy as np

from . import robust

_FMIX_1 = np.uint32(0x85EBCA6B)
_FMIX_2 = np.uint32(0xC2B2AE35)
_GOLDEN = np.uint32(0x9E3779B9)


def fmix32(h):
    h = np.asarray(h, np.uint32)
    h = h ^ (h >> np.uint32(16))
    h = (h * _FMIX_1).astype(np.uint32)
    h = h ^ (h >> np.uint32(13))
    h = (h * _FMIX_2).astype(np.uint32)
    return h ^ (h >> np.uint32(16))


def rademacher(seed, step, map_id, index):
    """Bit-exact twin of kernels.perturb.rademacher; broadcasts over array arguments."""
    with np.errstate(over="ignore"):
        u32 = lambda a: np.asarray(a).astype(np.int64).astype(np.uint32)  # noqa: E731 (two's complement)
        h = fmix32(u32(seed) + _GOLDEN)
        h = fmix32(h + u32(step) + _GOLDEN)
        h = fmix32(h + u32(map_id) + _GOLDEN)
        h = fmix32(h + u32(index) + _GOLDEN)
    return np.where(h >> np.uint32(31), 1.0, -1.0).astype(np.float32)


def perturb(texels, seed, step, map_id, eps, sign):
    z = rademacher(seed, step, map_id, np.arange(len(texels)))
    return (np.asarray(texels, np.float32) + np.float32(sign * eps) * z).astype(np.float32)


def perturb_channels(texels, seed, step, map_id, eps, sign, channels):
    """kernels/perturb.perturb_channels: one sign per channel, shared by every texel."""
    z = rademacher(seed, step, map_id, np.arange(len(texels)) % channels)
    return (np.asarray(texels, np.float32) + np.float32(sign * eps) * z).astype(np.float32)


def pixel_loss(image, image_plus, image_minus, target, target_weight, log_variance, colour_weights,
               ycocg, use_uncertainty, eps_stab, eps, central, per_channel=False):
    """Returns (loss, response, grad_log_variance), each [P] float64; arguments as the kernel's.
    per_channel: the response is [P, 3] w g_c dI_c (pixel_loss_update's channel_response = 1)."""
    w = np.asarray(target_weight, np.float64)
    rgb = np.asarray(image, np.float64)[:, :3]
    e = rgb - np.asarray(target, np.float64)
    s = np.asarray(log_variance, np.float64) if use_uncertainty else np.zeros(len(w))
    g = robust.robust_loss_grad_e(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    if central:
        di = (np.asarray(image_plus, np.float64)[:, :3] - np.asarray(image_minus, np.float64)[:, :3]) / (2 * eps)
    else:
        di = (np.asarray(image_plus, np.float64)[:, :3] - rgb) / eps
    loss = w * robust.robust_loss(e, s, colour_weights, ycocg, use_uncertainty, eps_stab)
    response = w[:, None] * g * di if per_channel else w * (g * di).sum(-1)
    ds = w * robust.robust_loss_grad_s(e, s, colour_weights, ycocg, eps_stab) if use_uncertainty else 0 * w
    off = w == 0
    loss[off], response[off], ds[off] = 0.0, 0.0, 0.0
    return loss, response, ds


def view_sums(loss, target_weight, views):
    return np.asarray(loss, np.float64).reshape(views, -1).sum(1), np.asarray(target_weight, np.float64).reshape(views, -1).sum(1)


def adam(param, grad, m, v, lr, beta1, beta2, eps, t, lo, hi, agreement_sum=None, spread=None, power=0.0):
    """Returns updated (param, m, v), float64; with power > 0 each step times
    min(|agreement_sum| / |spread|, 1)^power (1 where spread is 0)."""
    m = beta1 * m + (1 - beta1) * grad
    v = beta2 * v + (1 - beta2) * grad * grad
    a = 1.0
    if power > 0:
        s = np.abs(spread)
        a = np.where(s > 0, np.minimum(np.abs(agreement_sum) / np.where(s > 0, s, 1.0), 1.0) ** power, 1.0)
    p = param - a * lr * (m / (1 - beta1**t)) / (np.sqrt(v / (1 - beta2**t)) + eps)
    return (np.clip(p, lo, hi) if lo <= hi else p), m, v


# ---- mip chains and sampling weights (the engine's conventions, kernels/sampling.py) ----


def mip_sizes(w: int, h: int) -> list[tuple[int, int]]:
    sizes = [(w, h)]
    while sizes[-1] != (1, 1):
        w, h = max(w // 2, 1), max(h // 2, 1)
        sizes.append((w, h))
    return sizes


def box_matrix_1d(n: int) -> np.ndarray:
    """[max(n // 2, 1), n]: coarse[x] = (fine[2x] + fine[min(2x + 1, n - 1)]) / 2."""
    nc = max(n // 2, 1)
    d = np.zeros((nc, n))
    for x in range(nc):
        d[x, 2 * x] += 0.5
        d[x, min(2 * x + 1, n - 1)] += 0.5
    return d


def mip_matrices(w: int, h: int) -> list[np.ndarray]:
    """D^l: [w_l*h_l, w*h] level-l texels as linear combinations of level-0 texels (row-major)."""
    mats = [np.eye(w * h)]
    for (wl, hl) in mip_sizes(w, h)[:-1]:
        step = np.kron(box_matrix_1d(hl), box_matrix_1d(wl))  # row-major (y, x) flattening
        mats.append(step @ mats[-1])
    return mats


def mip_lambda(uv_dx, uv_dy, w0, h0, levels):
    dx = np.array([uv_dx[0] * w0, uv_dx[1] * h0], np.float32)
    dy = np.array([uv_dy[0] * w0, uv_dy[1] * h0], np.float32)
    rho2 = max(float(dx @ dx), float(dy @ dy))
    return float(np.clip(0.5 * np.log2(max(rho2, 1e-30)), 0.0, levels - 1))


def bilinear_vector(u, v, w, h) -> np.ndarray:
    """[w*h] bilinear weights of a wrapped glTF uv on a w x h level (duplicates summed)."""
    out = np.zeros(w * h)
    sx = (u - np.floor(u)) * w - 0.5
    sy = (v - np.floor(v)) * h - 0.5
    x0, y0 = int(np.floor(sx)), int(np.floor(sy))
    tx, ty = sx - x0, sy - y0
    for dy_, wy in ((0, 1 - ty), (1, ty)):
        for dx_, wx in ((0, 1 - tx), (1, tx)):
            out[((y0 + dy_) % h) * w + (x0 + dx_) % w] += wx * wy
    return out


def pixel_level_weights(uv, uv_dx, uv_dy, w0, h0, lod=None):
    """(level l, c [w_l*h_l]): the pixel samples level-0 texels with weights S_p = c @ D^l.
    lod: the engine-reported level of detail (clamped to the chain); None = from uv_dx, uv_dy."""
    sizes = mip_sizes(w0, h0)
    if lod is None:
        lam = mip_lambda(uv_dx, uv_dy, w0, h0, len(sizes))
    else:
        lam = float(np.clip(np.float32(lod), 0.0, len(sizes) - 1))
    lv = int(np.floor(lam))
    f = lam - lv
    c = (1 - f) * bilinear_vector(uv[0], uv[1], *sizes[lv])
    if f > 0:
        wl, hl = sizes[lv]
        step = np.kron(box_matrix_1d(hl), box_matrix_1d(wl))
        c = c + f * (bilinear_vector(uv[0], uv[1], *sizes[lv + 1]) @ step)
    return lv, c


def sampling_matrix(uv, uv_dx, uv_dy, material, w0, h0, m_index, lod=None):
    """[P, w0*h0] the engine's linear weights of material `m_index`'s level-0 texels per pixel."""
    mats = mip_matrices(w0, h0)
    s = np.zeros((len(uv), w0 * h0))
    for p in range(len(uv)):
        if material[p] == m_index:
            lv, c = pixel_level_weights(uv[p], uv_dx[p], uv_dy[p], w0, h0, None if lod is None else lod[p])
            s[p] = c @ mats[lv]
    return s


def scatter_gradient(response, material, uv, uv_dx, uv_dy, weight, layout, seed, step, map_id,
                     footprint_weighted=0, min_weight=0.0, lod=None):
    """Reference of scatter_response + perturbation_mip_level + gather_gradient.

    layout: warptex.textures.MapLayout; lod: [P] engine-reported levels of detail, None = the
    footprint formula. Returns (grad [layout.size], grad_weight [layout.size // C]).
    """
    C = layout.channels
    grad = np.zeros(layout.size)
    wsum = np.zeros(layout.size // C)
    for m in range(len(layout.offsets)):
        if layout.offsets[m] < 0:
            continue
        w0, h0, off = int(layout.widths[m]), int(layout.heights[m]), int(layout.offsets[m])
        n = w0 * h0
        z = rademacher(seed, step, map_id, off + np.arange(n * C)).astype(np.float64).reshape(n, C)
        mats = mip_matrices(w0, h0)
        num = np.zeros((n, C))
        wt = np.zeros(n)
        for p in range(len(response)):
            if material[p] != m or weight[p] == 0:
                continue
            lv, c = pixel_level_weights(uv[p], uv_dx[p], uv_dy[p], w0, h0, None if lod is None else lod[p])
            d_l = mats[lv]
            zbar = d_l @ z  # the perturbation the engine sees at level lv
            for k in np.nonzero(c > 0)[0]:
                kids = d_l[k] > 0
                scale = c[k] * d_l[k, kids] if footprint_weighted else 1.0
                num[kids] += response[p] * np.outer(np.broadcast_to(scale, kids.sum()), zbar[k])
                wt[kids] += weight[p] * c[k] * d_l[k, kids]
        g = np.where(wt[:, None] > 0, num / np.maximum(wt, min_weight)[:, None].clip(1e-300), 0.0)
        grad[off : off + n * C] = g.reshape(-1)
        wsum[off // C : off // C + n] = wt
    return grad, wsum


def sampled_gradient(response, material, uv, uv_dx, uv_dy, weight, layout, seed, step, map_id, min_weight=0.0,
                     lod=None):
    """Reference of kernels/sampled.py (scatter_sampled + gather_sampled, W_t as scatter_gradient):
    grad[t, c] = zeta_c (S^T r)[t, c] / max(W_t, min_weight), S the dense sampling matrix.
    response: [P, 3] r_p. Returns grad [layout.size]."""
    C = layout.channels
    grad = np.zeros(layout.size)
    r = np.asarray(response, np.float64)[:, :C]
    for m in range(len(layout.offsets)):
        if layout.offsets[m] < 0:
            continue
        w0, h0, off = int(layout.widths[m]), int(layout.heights[m]), int(layout.offsets[m])
        s = sampling_matrix(uv, uv_dx, uv_dy, material, w0, h0, m, lod)
        wt = s.T @ np.asarray(weight, np.float64)
        zeta = rademacher(seed, step, map_id, np.arange(C)).astype(np.float64)
        g = (s.T @ r) * zeta[None, :]
        g = np.where(wt[:, None] > 0, g / np.maximum(wt, min_weight)[:, None].clip(1e-300), 0.0)
        grad[off: off + w0 * h0 * C] = g.reshape(-1)
    return grad


def blur_gradient_masked(grad: np.ndarray, seen: np.ndarray, sigma: float, radius: int) -> np.ndarray:
    """numpy twin of kernels/smoothing.blur_axis_masked (both passes) on one material's map:
    grad [H, W, C], seen [H, W] bool -> seen * (G * (grad seen)) / (G * seen), G the separable
    Gaussian of `sigma` texels with taps -radius..radius, wrap addressing, x first."""
    g = np.asarray(grad, np.float64)
    s = np.asarray(seen, np.float64)
    taps = np.arange(-radius, radius + 1)
    weights = np.exp(-(taps.astype(np.float64) ** 2) / (2.0 * sigma * sigma))

    def along(a, axis):
        return sum(w * np.roll(a, -int(k), axis=axis) for k, w in zip(taps, weights))

    num = along(along(g * s[..., None], 1), 0)
    den = along(along(s, 1), 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where((s > 0)[..., None] & (den > 0)[..., None], num / den[..., None], 0.0)
    return out
