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
    """Moments [..., 23] -> (X [..., 4, 4], Y [..., 4, 3], sum w ||I||^2 [...]), for one view or
    all of them at once (the refits run every 10 steps, and a loop over the views in Python was
    most of a refit's host time at 36 views)."""
    m = np.asarray(m, np.float64)
    xx = np.zeros(m.shape[:-1] + (4, 4))
    xx[..., _IU[0], _IU[1]] = m[..., :10]
    xx[..., _IU[1], _IU[0]] = m[..., :10]
    ii = m[..., 22] if m.shape[-1] > 22 else np.zeros(m.shape[:-1])
    return xx, m[..., 10:22].reshape(m.shape[:-1] + (4, 3)), ii


def _pack(xx, xy, ii) -> np.ndarray:
    return np.concatenate([xx[..., _IU[0], _IU[1]], xy.reshape(xy.shape[:-2] + (12,)), np.asarray(ii)[..., None]], -1)


def untransform_moments(moments: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """Moments of targets seen through their maps (x' = H x, H = [A | c; 0 1]) -> the moments of
    the untransformed targets: X = H^-1 X' H^-T, Y = H^-1 Y'. Exact, so no untransformed copy of
    the targets is kept on the device."""
    xx, xy, ii = _unpack(moments)
    h = np.repeat(np.eye(4)[None], len(xx), 0)
    h[:, :3] = transforms
    hi = np.linalg.inv(h)
    return _pack(hi @ xx @ np.swapaxes(hi, 1, 2), hi @ xy, ii)


def solve_transforms(moments: np.ndarray, shrinkage: float, offset: bool = True,
                     cross_shrinkage: float | None = None, prior: float = 0.0,
                     centre: np.ndarray | None = None) -> np.ndarray:
    """[V,23] moments -> [V,3,4] per-view affine maps (offset) or linear ones (c = 0), before the
    median gauge.

    Minimizes, per output channel r, sum_p w_p (a_r . x_p - I_pr)^2 + N (shrinkage (a_rr - 1)^2 +
    cross_shrinkage sum_{k != r} a_rk^2 + shrinkage c_r^2), N = sum_p w_p (so the pull toward the identity does not
    depend on the pixel count); cross_shrinkage None = shrinkage (a ridge toward [1 | 0]).
    `prior` > 0 adds N prior ||[A | c] - centre||^2 (centre [V,3,4], where the maps started:
    ViewColourTransforms.start_from; None: the identity), every entry alike."""
    cross = shrinkage if cross_shrinkage is None else cross_shrinkage
    V = moments.shape[0]
    out = np.repeat(_IDENTITY[None], V, 0)
    k = 4 if offset else 3
    xx, xy, _ = _unpack(moments)
    n = xx[:, 3, 3]
    # pull[r] on the diagonal of channel r's system: the gain toward 1 and (with offset) the
    # offset toward 0 by `shrinkage`, the cross terms toward 0 by `cross`.
    pull = np.full((3, k), cross)
    pull[np.arange(3), np.arange(3)] = shrinkage
    if offset:  # the offset is not a cross term: pulled toward 0 like a gain toward 1
        pull[:, 3] = shrinkage
    pull = n[:, None, None] * pull[None]  # [V,3,k]
    rhs = np.swapaxes(xy[:, :k, :3], 1, 2).copy()  # [V,3,k]
    rhs[:, np.arange(3), np.arange(3)] += shrinkage * n[:, None]
    if prior > 0:  # a second ridge, toward the start: only on this path, so prior 0 is the old fit bit for bit
        pull = pull + prior * n[:, None, None]
        centre = np.broadcast_to(_IDENTITY, (V, 3, 4)) if centre is None else np.asarray(centre, np.float64)
        rhs += prior * n[:, None, None] * centre[:, :, :k]
    systems = xx[:, None, :k, :k] + pull[..., None] * np.eye(k)  # [V,3,k,k]
    fitted = n > 0
    try:
        out[fitted, :, :k] = np.linalg.solve(systems[fitted], rhs[fitted][..., None])[..., 0]
    except np.linalg.LinAlgError:  # a singular view: each system on its own, the identity where singular
        for v in np.flatnonzero(fitted):
            for r in range(3):
                try:
                    out[v, r, :k] = np.linalg.solve(systems[v, r], rhs[v, r])
                except np.linalg.LinAlgError:
                    out[v, r] = _IDENTITY[r]
    return out


def residual_energy(moments: np.ndarray, transforms: np.ndarray) -> np.ndarray:
    """[V] sum_p w_p ||[A | c] x_p - I_p||^2 of each view's map, from its moments."""
    xx, xy, ii = _unpack(moments)
    b = np.asarray(transforms, np.float64)
    return np.trace(b @ xx @ np.swapaxes(b, 1, 2), axis1=1, axis2=2) - 2.0 * np.trace(b @ xy, axis1=1, axis2=2) + ii


_GREY = np.ones(3) / np.sqrt(3.0)
_GREY_CROSS = np.array([[0, -_GREY[2], _GREY[1]], [_GREY[2], 0, -_GREY[0]], [-_GREY[1], _GREY[0], 0]])
"""K, the cross product with the unit grey axis: R(theta) = I + sin(theta) K + (1 - cos(theta)) K^2."""


def hue_rotation(angles: np.ndarray) -> np.ndarray:
    """[...] angles (radians) -> [..., 3, 3] rotations about the grey axis (Rodrigues)."""
    a = np.asarray(angles, np.float64)[..., None, None]
    return np.eye(3) + np.sin(a) * _GREY_CROSS + (1.0 - np.cos(a)) * (_GREY_CROSS @ _GREY_CROSS)


HUE_RANGE = np.deg2rad(60.0)
"""The hue maps' search covers rotations of up to this either way (the benchmark's casts are
20-40 degrees); HUE_STEP apart, then refined by a parabola through the best three."""
HUE_STEP = np.deg2rad(1.0)


def hue_grid() -> np.ndarray:
    """The angles the hue search tries: -HUE_RANGE to HUE_RANGE, HUE_STEP apart."""
    return np.arange(-HUE_RANGE, HUE_RANGE + 0.5 * HUE_STEP, HUE_STEP)


def refine_minimum(grid: np.ndarray, objective: np.ndarray) -> np.ndarray:
    """[V] each row's minimum of `objective` [V, len(grid)], refined by the parabola through the
    best grid point and its two neighbours (held within one step of it)."""
    best = np.clip(objective.argmin(1), 1, grid.size - 2)
    f0, f1, f2 = (np.take_along_axis(objective, (best + k)[:, None], 1)[:, 0] for k in (-1, 0, 1))
    curve = f0 - 2.0 * f1 + f2
    shift = np.where(curve > 0, 0.5 * (f0 - f2) / np.where(curve > 0, curve, 1.0), 0.0)
    return grid[best] + np.clip(shift, -1.0, 1.0) * (grid[1] - grid[0])


def solve_hue_transforms(moments: np.ndarray, shrinkage: float, prior: float = 0.0,
                         centre: np.ndarray | None = None) -> np.ndarray:
    """[V,23] moments -> [V,3,4] linear maps A = R(theta) D: per-channel gains D, then a rotation
    about the grey axis. Four numbers a view, where the full 3 x 3 has nine: a hue cast is a
    rotation about the grey axis, and on an asset whose colours lie near one line (Suzanne: 99%
    of its variance on one axis) the full map's extra terms are not determined by the view at
    all, while the rotation and the gains are.

    For a given theta the gains have a closed form (||R D t - I|| = ||D t - R^T I||: a diagonal
    fit onto the rotated render), with the same pulls as solve_transforms: each gain toward 1 by
    `shrinkage`, the whole map toward `centre` by `prior` (||R D - C|| = ||D - R^T C||).
    theta is searched over +-HUE_RANGE."""
    V = moments.shape[0]
    xx, xy, ii = _unpack(moments)
    n = xx[:, 3, 3]
    centre = (np.broadcast_to(_IDENTITY, (V, 3, 4)) if centre is None else np.asarray(centre, np.float64))[:, :, :3]
    # R = I + sin(theta) K + (1 - cos(theta)) K^2, so each quantity linear in R is three terms
    # computed once: b_c = sum_p w t_c (R^T I)_c = (Y R)_cc and (R^T C)_cc, and, with R
    # orthogonal, ||R D t - I||^2 summed = sum_c d_c^2 X_cc - 2 sum_c d_c b_c + sum ||I||^2 and
    # ||R D - C||^2 = sum_c (d_c - (R^T C)_cc)^2 + ||C||^2 - sum_c (R^T C)_cc^2.
    basis = np.stack([np.eye(3), _GREY_CROSS, _GREY_CROSS @ _GREY_CROSS])  # [3 terms, 3, 3]
    # Channel-first [3 channels, V, 3 terms]: the channel sums below are two adds, where numpy's
    # reductions over a trailing axis of 3 were most of the search's time.
    b_terms = np.einsum("vcr,jrc->cvj", xy[:, :3, :3], basis)  # (Y R_j)_cc
    c_terms = np.einsum("jrc,vrc->cvj", basis, centre)  # (R_j^T C)_cc
    x_diag = np.diagonal(xx[:, :3, :3], axis1=1, axis2=2).T[:, :, None]  # [3,V,1]
    c_norm = (centre ** 2).sum((1, 2))[:, None]
    pull_s, pull_p = (shrinkage * n)[:, None], (prior * n)[:, None]  # [V,1]
    den = np.maximum(x_diag + pull_s + pull_p, 1e-30)

    def fit(theta):  # theta [V, T] -> (gains [3,V,T], objective [V,T])
        s1, c1 = np.sin(theta), 1.0 - np.cos(theta)
        b = b_terms[..., :1] + b_terms[..., 1:2] * s1 + b_terms[..., 2:] * c1  # [3,V,T]
        rcd = c_terms[..., :1] + c_terms[..., 1:2] * s1 + c_terms[..., 2:] * c1
        d = (b + pull_s + pull_p * rcd) / den
        per = d * d * x_diag - 2.0 * d * b + pull_s * (d - 1.0) ** 2 + pull_p * ((d - rcd) ** 2 - rcd * rcd)
        return d, per[0] + per[1] + per[2] + ii[:, None] + pull_p * c_norm

    grid = hue_grid()
    theta = refine_minimum(grid, fit(np.broadcast_to(grid, (V, grid.size)))[1])
    d, _ = fit(theta[:, None])
    out = np.repeat(_IDENTITY[None], V, 0)
    fitted = n > 0
    out[fitted, :, :3] = (hue_rotation(theta) * d[:, :, 0].T[:, None, :])[fitted]
    return out


def select_transforms(moments: np.ndarray, shrinkage: float, cross_shrinkage: float, offset: bool,
                      min_cross_gain: float, prior: float = 0.0, centre: np.ndarray | None = None,
                      min_hue_gain: float = -1.0) -> np.ndarray:
    """Per view, the diagonal map (gains, plus c with offset); the hue map (solve_hue_transforms,
    linear maps only) where it leaves at most (1 - min_hue_gain) of the diagonal map's residual
    energy (negative: never); and the full map where it leaves at most (1 - min_cross_gain) of what
    the map chosen so far leaves. All are pulled toward `centre` by `prior` (solve_transforms)."""
    full = solve_transforms(moments, shrinkage, offset, cross_shrinkage, prior, centre)
    full_energy = residual_energy(moments, full)
    # The same solver with the cross terms pinned at 0 (a pull 1e6 x the pixel weight: below
    # 1e-6 of a gain, and no second code path).
    chosen = solve_transforms(moments, shrinkage, offset, 1e6, prior, centre)
    energy = residual_energy(moments, chosen)
    if min_hue_gain >= 0 and not offset:
        hue = solve_hue_transforms(moments, shrinkage, prior, centre)
        hue_energy = residual_energy(moments, hue)
        take = hue_energy < (1.0 - min_hue_gain) * energy
        chosen = np.where(take[:, None, None], hue, chosen)
        energy = np.where(take, hue_energy, energy)
    keep = full_energy < (1.0 - min_cross_gain) * energy
    return np.where(keep[:, None, None], full, chosen)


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
                 cross_shrinkage: float = 1e-5, min_cross_gain: float = 0.2, min_hue_gain: float = -1.0):
        self.V, self.pixels_per_view, self.device = views, pixels_per_view, device
        self.shrinkage, self.cross_shrinkage = float(shrinkage), float(cross_shrinkage)
        self.min_cross_gain = float(min_cross_gain)
        self.min_hue_gain = float(min_hue_gain)  # negative: no hue maps
        self.offset = bool(offset)  # False: linear maps, c = 0
        self.current = np.repeat(_IDENTITY[None], views, 0)
        self.centre = self.current.copy()  # where the maps started: what `prior` pulls toward
        self.transforms = wp.array(self.current.reshape(-1).astype(np.float32), dtype=float, device=device)
        # One buffer for the moments and the clipped pixels' part, so that a refit reads both
        # back with one copy (one sync) when it splits them.
        self._sums = wp.zeros(views * (kernels.MOMENTS + kernels.CLIPPED_MOMENTS), dtype=float, device=device)
        self._moments = self._sums[:views * kernels.MOMENTS]
        self._clipped_moments = self._sums[views * kernels.MOMENTS:]
        self._scale = wp.zeros(views, dtype=float, device=device)  # log c_v^2 of the robust weights
        self._no_clip = wp.zeros(1, dtype=wp.uint8, device=device)  # the kernel's unread inputs without a split
        self.skipped = np.zeros(views, bool)  # the views whose last refit left their clipped pixels out

    def refit(self, warped: wp.array, image: wp.array, weight: wp.array, log_variance: wp.array,
              log_scale: np.ndarray, use_uncertainty: bool, prior: float = 0.0,
              clipped: wp.array | None = None, clipped_share: float | None = None) -> None:
        """Fit each view's whole map onto `image` again: the moments of the currently transformed
        targets, carried back through the current maps, then the gauge; `prior` pulls the maps
        toward where they started (OptimizeConfig.colour_prior). With `clipped` (the warped
        target's flags, DeformationGrids.clipped) and `clipped_share`, a view whose pixels with a
        clipped channel are more than that share of its pixels (by mask and coverage) is fitted
        without them (OptimizeConfig.colour_clipped_share); `self.skipped` tells which views were."""
        split = clipped is not None and clipped_share is not None
        (self._sums if split else self._moments).zero_()
        self._scale.assign(np.asarray(log_scale, np.float32))
        threads = threads_per_view(self.pixels_per_view)
        wp.launch(kernels.colour_moments, dim=self.V * threads, device=self.device,
                  inputs=[warped, image, weight, log_variance, self._scale, int(bool(use_uncertainty)),
                          self.pixels_per_view, threads, clipped if split else self._no_clip, int(split)],
                  outputs=[self._moments, self._clipped_moments if split else self._moments])
        sums = (self._sums if split else self._moments).numpy().astype(np.float64)
        moments = sums[:self.V * kernels.MOMENTS].reshape(self.V, kernels.MOMENTS)
        self.skipped[:] = False
        if split:
            # A clipped channel only bounds the true value; taken at face value it pulls the map
            # off the cast's inverse. The gate reads the share of the view's pixels (by mask and
            # coverage), not of the fit's robust weights: those move with the fit, and weighed a
            # hue cast's clipped pixels 2-10x less than the rest in a test. The views whose few
            # clipped pixels are the asset's own black texels (at most 0.75% of any uncast view
            # of the five bench assets) keep all their pixels.
            part = sums[self.V * kernels.MOMENTS:].reshape(self.V, kernels.CLIPPED_MOMENTS)
            self.skipped[:] = part[:, 23] > float(clipped_share) * np.maximum(part[:, 24], 1e-30)
            part = part[:, :kernels.MOMENTS]
            moments = np.where(self.skipped[:, None], moments - part, moments)
        fitted = select_transforms(untransform_moments(moments, self.current), self.shrinkage,
                                   self.cross_shrinkage, self.offset, self.min_cross_gain, prior, self.centre,
                                   self.min_hue_gain)
        fitted = np.where(plausible(fitted)[:, None, None], fitted, self.current)
        self.current = median_gauge(fitted)
        self.transforms.assign(self.current.reshape(-1).astype(np.float32))

    def start_from(self, transforms: np.ndarray) -> None:
        """Set every view's map ([V,3,4], e.g. colour_overlap.overlap_maps) before the first refit."""
        self.current = np.asarray(transforms, np.float64).reshape(self.V, 3, 4).copy()
        self.centre = self.current.copy()
        self.transforms.assign(self.current.reshape(-1).astype(np.float32))

    def numpy(self) -> np.ndarray:
        """[V,3,4] float32 per-view [A | c]."""
        return self.current.astype(np.float32).copy()
