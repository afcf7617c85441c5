"""The exact texture gradient of an engine that is linear in one map (``unlit``, ``lambert``
without tone mapping or a clamped frame), and a fit that uses it: the yardstick of the
finite-difference estimator's noise floor (benchmark suite ``noise``, tests).

For such an engine a pixel is I_p = a_p * (S_p T) + b_p: S_p the sampler's trilinear weights of
the level-0 texels (the mip chain is a linear box filter), a_p the shading factor per channel.
The gradient of sum_p L_p(I_p) is then S^T (a * dL/dI), computed here with numpy: bilinear taps
scattered on each mip level, then carried down the box filter's transpose. This lives in the
references and the benchmark only; the optimizer never sees it (it is not a black box).
"""
from __future__ import annotations

import math

import numpy as np

from .gradient import box_matrix_1d, mip_sizes


def _lambda(uv_dx, uv_dy, w0, h0, levels):
    """Per pixel mip lambda (the engine's formula, as reference/gradient.mip_lambda)."""
    dx = np.stack([uv_dx[:, 0] * w0, uv_dx[:, 1] * h0], -1).astype(np.float32)
    dy = np.stack([uv_dy[:, 0] * w0, uv_dy[:, 1] * h0], -1).astype(np.float32)
    rho2 = np.maximum((dx * dx).sum(-1), (dy * dy).sum(-1))
    return np.clip(0.5 * np.log2(np.maximum(rho2, 1e-30)), 0.0, levels - 1)


def _bilinear_taps(uv, w, h):
    """(index [N,4], weight [N,4]) of wrapped bilinear taps on a w x h level."""
    sx = (uv[:, 0] - np.floor(uv[:, 0])) * w - 0.5
    sy = (uv[:, 1] - np.floor(uv[:, 1])) * h - 0.5
    x0, y0 = np.floor(sx), np.floor(sy)
    tx, ty = sx - x0, sy - y0
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    idx, wts = [], []
    for oy, wy in ((0, 1 - ty), (1, ty)):
        for ox, wx in ((0, 1 - tx), (1, tx)):
            idx.append(((y0 + oy) % h) * w + (x0 + ox) % w)
            wts.append(wx * wy)
    return np.stack(idx, -1), np.stack(wts, -1)


class LinearSampler:
    """S and S^T of one material's map for a fixed uv map (flat per-pixel arrays)."""

    def __init__(self, material, uv, uv_dx, uv_dy, m_index, width, height):
        self.w0, self.h0 = int(width), int(height)
        self.sizes = mip_sizes(self.w0, self.h0)
        self.pixels = np.nonzero(np.asarray(material) == m_index)[0]
        uv, uv_dx, uv_dy = (np.asarray(a, np.float64)[self.pixels] for a in (uv, uv_dx, uv_dy))
        lam = _lambda(uv_dx, uv_dy, self.w0, self.h0, len(self.sizes))
        lv = np.floor(lam).astype(np.int64)
        f = lam - lv
        # Per level: the pixels reading it, their taps and trilinear weights.
        self.taps = []
        for level, (w, h) in enumerate(self.sizes):
            for sel, scale in ((lv == level, 1 - f), (lv + 1 == level, f)):
                keep = sel & (scale > 0)
                if not keep.any():
                    continue
                idx, wts = _bilinear_taps(uv[keep], w, h)
                self.taps.append((level, np.nonzero(keep)[0], idx, wts * scale[keep, None]))
        self.down = [(box_matrix_1d(h), box_matrix_1d(w)) for (w, h) in self.sizes[:-1]]

    def _mips(self, image):
        chain = [image]
        for dy, dx in self.down:
            chain.append(np.einsum("ij,jkc,lk->ilc", dy, chain[-1], dx, optimize=True))
        return chain

    def sample(self, image):
        """[H0,W0,C] level-0 map -> [N,C] samples of the uv map's pixels of this material."""
        chain = self._mips(np.asarray(image, np.float64))
        out = np.zeros((len(self.pixels), image.shape[2]))
        for level, rows, idx, wts in self.taps:
            flat = chain[level].reshape(-1, image.shape[2])
            out[rows] += (flat[idx] * wts[..., None]).sum(1)
        return out

    def transpose(self, values, channels):
        """[N,C] per-pixel values -> [H0,W0,C] = S^T values."""
        acc = [np.zeros((h * w, channels)) for (w, h) in self.sizes]
        for level, rows, idx, wts in self.taps:
            for c in range(channels):
                acc[level][:, c] += np.bincount(idx.ravel(), (wts * values[rows, c, None]).ravel(),
                                                minlength=acc[level].shape[0])
        grid = acc[-1].reshape(self.sizes[-1][1], self.sizes[-1][0], channels)
        for level in range(len(self.sizes) - 2, -1, -1):
            dy, dx = self.down[level]
            w, h = self.sizes[level]
            grid = np.einsum("ij,ikc,kl->jlc", dy, grid, dx, optimize=True) + acc[level].reshape(h, w, channels)
        return grid


def _adam(param, grad, m, v, t, lr, betas, eps, lo=0.0, hi=1.0):
    b1, b2 = betas
    m[:] = b1 * m + (1 - b1) * grad
    v[:] = b2 * v + (1 - b2) * grad * grad
    param -= lr * (m / (1 - b1**t)) / (np.sqrt(v / (1 - b2**t)) + eps)
    np.clip(param, lo, hi, out=param)


def exact_fit(engine, cameras, targets, masks, start, name="base_color", steps=400, lr=1e-2,
              lr_decay=1.0, betas=(0.9, 0.999), adam_eps=1e-8):
    """Adam on one map with the exact gradient of the plain L2 loss sum_p w_p ||I_p - t_p||^2,
    w = mask * coverage, through an engine linear in that map. Same rate schedule as
    OptimizeConfig (cosine from lr to lr * lr_decay). Returns the fitted Textures."""
    uvm = engine.uv_map(cameras)
    material, uv, uv_dx, uv_dy, coverage = (np.asarray(a.numpy()) for a in
                                            (uvm.material, uvm.uv, uvm.uv_dx, uvm.uv_dy, uvm.coverage))
    layout = start.layouts[name]
    C = layout.channels
    ones, zeros = start.copy(), start.copy()
    ones.data[name] = np.ones_like(start[name])
    zeros.data[name] = np.zeros_like(start[name])
    b = engine.render_numpy(cameras, zeros)[..., :3].reshape(-1, 3)
    a = engine.render_numpy(cameras, ones)[..., :3].reshape(-1, 3) - b
    weight = coverage.reshape(-1) * (np.ones(len(coverage)) if masks is None else np.asarray(masks).reshape(-1))
    tgt = np.asarray(targets, np.float64)[..., :3].reshape(-1, 3)
    samplers = [(m, LinearSampler(material, uv, uv_dx, uv_dy, m, layout.widths[m], layout.heights[m]))
                for m in range(len(layout.offsets)) if layout.offsets[m] >= 0]
    param = np.asarray(start[name], np.float64).copy()
    mom, vel = np.zeros_like(param), np.zeros_like(param)
    out = start.copy()
    for step in range(steps):
        frac = step / max(steps - 1, 1)
        scale = lr_decay + (1 - lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
        out.data[name] = param.astype(np.float32)
        image = engine.render_numpy(cameras, out)[..., :3].reshape(-1, 3)
        g_pixel = 2.0 * weight[:, None] * (image - tgt) * a  # dL/dI times the engine's dI/d(sample)
        grad = np.zeros_like(param)
        for m, sampler in samplers:
            h, w, off = int(layout.heights[m]), int(layout.widths[m]), int(layout.offsets[m])
            gm = sampler.transpose(g_pixel[sampler.pixels, :C] if C == 3 else g_pixel[sampler.pixels].sum(1, keepdims=True), C)
            grad[off:off + h * w * C] = gm.reshape(-1)
        _adam(param, grad, mom, vel, step + 1, lr * scale, betas, adam_eps)
    out.data[name] = param.astype(np.float32)
    return out


__all__ = ["LinearSampler", "exact_fit"]
