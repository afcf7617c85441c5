"""Per-view colour transforms (target side): generative views disagree in exposure, white
balance and hue. Each view gets a linear map of linear RGB, t' = A t (affine, + c, with
`OptimizeConfig.colour_offset`), fitted by robust weighted least squares of the warped target
onto the current render (kernels/colour.py), with the views' median map factored out so that the
majority of views sets the colours: the texture takes the consensus, and a view that disagrees is
corrected rather than averaged into a tint. The paper has no such term;
`OptimizeConfig.colour_correction` turns it off.

Each refit fits a view's whole map again (from the moments of its untransformed target), not an
increment on the last: a map fitted while the texture was still wrong is not kept once the
texture is right. A view's map is a diagonal one (per-channel gains: exposure, white balance)
unless the full 3 x 3 explains clearly more of its residual (a hue cast): on a nearly grey asset
the cross terms are fitted from noise and hallucinated colours, and move the map far off.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from .estimator import threads_per_view
from .kernels import colour as kernels

_IDENTITY = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], np.float64)
_IU = np.triu_indices(4)
MAX_GAIN = 4.0
"""A refit whose map has a singular value beyond [1 / MAX_GAIN, MAX_GAIN] (two stops) is not a
colour cast but a failed fit: the view keeps its previous map."""


def _unpack(m: np.ndarray):
    """One view's moments -> (X [4,4], Y [4,3], sum w ||I||^2)."""
    xx = np.zeros((4, 4))
    xx[_IU] = m[:10]
    xx = xx + np.triu(xx, 1).T
    return xx, m[10:22].reshape(4, 3), (m[22] if len(m) > 22 else 0.0)


def _pack(xx, xy, ii) -> np.ndarray:
    return np.concatenate([xx[_IU], xy.reshape(-1), [ii]])


def untransform_moments(moments: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """Moments of targets seen through their maps (x' = H x, H = [A | c; 0 1]) -> the moments of
    the untransformed targets: X = H^-1 X' H^-T, Y = H^-1 Y'. Exact, so no untransformed copy of
    the targets is kept on the device."""
    out = np.array(moments, np.float64)
    for v in range(len(out)):
        xx, xy, ii = _unpack(out[v])
        h = np.eye(4)
        h[:3] = transforms[v]
        hi = np.linalg.inv(h)
        out[v] = _pack(hi @ xx @ hi.T, hi @ xy, ii)
    return out


def solve_transforms(moments: np.ndarray, shrinkage: float, offset: bool = True,
                     cross_shrinkage: float | None = None) -> np.ndarray:
    """[V,23] moments -> [V,3,4] per-view affine maps (offset) or linear ones (c = 0), before the
    median gauge.

    Minimizes, per output channel r, sum_p w_p (a_r . x_p - I_pr)^2 + N (shrinkage (a_rr - 1)^2 +
    cross_shrinkage sum_{k != r} a_rk^2 + shrinkage c_r^2), N = sum_p w_p (so the pull toward the identity does not
    depend on the pixel count); cross_shrinkage None = shrinkage (a ridge toward [1 | 0])."""
    cross = shrinkage if cross_shrinkage is None else cross_shrinkage
    V = moments.shape[0]
    out = np.repeat(_IDENTITY[None], V, 0)
    k = 4 if offset else 3
    for v in range(V):
        xx, xy, _ = _unpack(moments[v])
        n = xx[3, 3]
        if not n > 0:
            continue
        for r in range(3):
            pull = np.full(k, cross * n)
            pull[r] = shrinkage * n
            if offset:  # the offset is not a cross term: pulled toward 0 like a gain toward 1
                pull[3] = shrinkage * n
            rhs = xy[:k, r].copy()
            rhs[r] += shrinkage * n
            try:
                out[v, r, :k] = np.linalg.solve(xx[:k, :k] + np.diag(pull), rhs)
            except np.linalg.LinAlgError:
                out[v, r] = _IDENTITY[r]
    return out


def residual_energy(moments: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """[V] sum_p w_p ||[A | c] x_p - I_p||^2 of each view's map, from its moments."""
    out = np.zeros(len(moments))
    for v in range(len(moments)):
        xx, xy, ii = _unpack(moments[v])
        b = transforms[v]
        out[v] = np.trace(b @ xx @ b.T) - 2.0 * np.trace(b @ xy) + ii
    return out


def select_transforms(moments: np.ndarray, shrinkage: float, cross_shrinkage: float, offset: bool,
                      min_cross_gain: float) -> np.ndarray:
    """Per view, the full map where it leaves at most (1 - min_cross_gain) of the residual energy
    the diagonal map (gains, plus c with offset) leaves, else the diagonal map."""
    full = solve_transforms(moments, shrinkage, offset, cross_shrinkage)
    # The same solver with the cross terms pinned at 0 (a pull 1e6 x the pixel weight: below
    # 1e-6 of a gain, and no second code path).
    diagonal = solve_transforms(moments, shrinkage, offset, 1e6)
    keep = residual_energy(moments, full) < (1.0 - min_cross_gain) * residual_energy(moments, diagonal)
    return np.where(keep[:, None, None], full, diagonal)


def median_gauge(transforms: np.ndarray) -> np.ndarray:
    """Factor the views' elementwise median map out of every view's map: H_v <- H_med^-1 H_v
    (homogeneous 4 x 4), so a map common to most views (the texture is not there yet) does not
    move the targets, and the majority's colours are the reference."""
    V = transforms.shape[0]
    h = np.zeros((V, 4, 4))
    h[:, :3] = transforms
    h[:, 3, 3] = 1.0
    med = np.median(h, axis=0)
    try:
        inv = np.linalg.inv(med)
    except np.linalg.LinAlgError:
        return transforms
    return np.einsum("ab,vbc->vac", inv, h)[:, :3]


def plausible(transforms: np.ndarray) -> np.ndarray:
    """[V] bool: every singular value of A within [1 / MAX_GAIN, MAX_GAIN], and finite."""
    a = transforms[:, :, :3]
    ok = np.isfinite(transforms).all((1, 2))
    sv = np.linalg.svd(np.where(ok[:, None, None], a, np.eye(3)), compute_uv=False)
    return ok & (sv.max(1) <= MAX_GAIN) & (sv.min(1) >= 1.0 / MAX_GAIN)


class ViewColourTransforms:
    """The per-view maps of one batch of views, on the device ([V*12] floats)."""

    def __init__(self, views: int, pixels_per_view: int, device, shrinkage: float = 1e-6, offset: bool = False,
                 cross_shrinkage: float = 1e-5, min_cross_gain: float = 0.2):
        self.V, self.pixels_per_view, self.device = views, pixels_per_view, device
        self.shrinkage, self.cross_shrinkage = float(shrinkage), float(cross_shrinkage)
        self.min_cross_gain = float(min_cross_gain)
        self.offset = bool(offset)  # False: linear maps, c = 0
        self.current = np.repeat(_IDENTITY[None], views, 0)
        self.transforms = wp.array(self.current.reshape(-1).astype(np.float32), dtype=float, device=device)
        self._moments = wp.zeros(views * kernels.MOMENTS, dtype=float, device=device)
        self._scale = wp.zeros(views, dtype=float, device=device)  # log c_v^2 of the robust weights

    def refit(self, warped: wp.array, image: wp.array, weight: wp.array, log_variance: wp.array,
              log_scale: np.ndarray, use_uncertainty: bool) -> None:
        """Fit each view's whole map onto `image` again: the moments of the currently transformed
        targets, carried back through the current maps, then the gauge."""
        self._moments.zero_()
        self._scale.assign(np.asarray(log_scale, np.float32))
        threads = threads_per_view(self.pixels_per_view)
        wp.launch(kernels.colour_moments, dim=self.V * threads, device=self.device,
                  inputs=[warped, image, weight, log_variance, self._scale, int(bool(use_uncertainty)),
                          self.pixels_per_view, threads], outputs=[self._moments])
        moments = self._moments.numpy().reshape(self.V, kernels.MOMENTS).astype(np.float64)
        fitted = select_transforms(untransform_moments(moments, self.current), self.shrinkage,
                                   self.cross_shrinkage, self.offset, self.min_cross_gain)
        fitted = np.where(plausible(fitted)[:, None, None], fitted, self.current)
        self.current = median_gauge(fitted)
        self.transforms.assign(self.current.reshape(-1).astype(np.float32))

    def numpy(self) -> np.ndarray:
        """[V,3,4] float32 per-view [A | c]."""
        return self.current.astype(np.float32).copy()
