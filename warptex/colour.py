"""Per-view colour transforms (target side): generative views disagree in exposure, white
balance and hue. Each view gets a linear map of linear RGB, t' = A t (affine, + c, with
`OptimizeConfig.colour_offset`), fitted by weighted least squares of the warped target onto the
current render (kernels/colour.py), shrunk toward the identity, with the views' median map
factored out so that the majority of views sets the
colours: the texture takes the consensus, and a view that disagrees is corrected rather than
averaged into a tint. The paper has no such term; `OptimizeConfig.colour_correction` turns it off.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from .estimator import threads_per_view
from .kernels import colour as kernels

_IDENTITY = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], np.float64)


def solve_transforms(moments: np.ndarray, shrinkage: float, offset: bool = True) -> np.ndarray:
    """[V,22] moments -> [V,3,4] per-view affine maps (offset) or linear ones (c = 0), before the
    median gauge.

    Minimizes sum_p w_p ||A t_p + c - I_p||^2 + shrinkage * N ||[A | c] - [1 | 0]||^2 with
    N = sum_p w_p, so the pull toward the identity does not depend on the pixel count."""
    V = moments.shape[0]
    out = np.repeat(_IDENTITY[None], V, 0)
    iu = np.triu_indices(4)
    for v in range(V):
        xx = np.zeros((4, 4))
        xx[iu] = moments[v, :10]
        xx = xx + np.triu(xx, 1).T
        xy = moments[v, 10:].reshape(4, 3)
        n = xx[3, 3]
        if not n > 0:
            continue
        lam = shrinkage * n
        k = 4 if offset else 3
        try:
            b = np.linalg.solve(xx[:k, :k] + lam * np.eye(k), xy[:k] + lam * _IDENTITY.T[:k])
        except np.linalg.LinAlgError:
            continue
        out[v, :, :k] = b.T
    return out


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


class ViewColourTransforms:
    """The per-view maps of one batch of views, on the device ([V*12] floats)."""

    def __init__(self, views: int, pixels_per_view: int, device, shrinkage: float = 1e-3, offset: bool = False):
        self.V, self.pixels_per_view, self.device = views, pixels_per_view, device
        self.shrinkage = float(shrinkage)
        self.offset = bool(offset)  # False: linear maps, c = 0
        self.current = np.repeat(_IDENTITY[None], views, 0)
        self.transforms = wp.array(self.current.reshape(-1).astype(np.float32), dtype=float, device=device)
        self._moments = wp.zeros(views * kernels.MOMENTS, dtype=float, device=device)

    def refit(self, warped: wp.array, image: wp.array, weight: wp.array, log_variance: wp.array,
              use_uncertainty: bool) -> None:
        """Fit a correction of the currently transformed targets onto `image` and compose it with
        the current maps (so no untransformed copy of the targets is kept)."""
        self._moments.zero_()
        threads = threads_per_view(self.pixels_per_view)
        wp.launch(kernels.colour_moments, dim=self.V * threads, device=self.device,
                  inputs=[warped, image, weight, log_variance, int(bool(use_uncertainty)), self.pixels_per_view,
                          threads], outputs=[self._moments])
        moments = self._moments.numpy().reshape(self.V, kernels.MOMENTS).astype(np.float64)
        h_cur = np.zeros((self.V, 4, 4))
        h_cur[:, :3], h_cur[:, 3, 3] = self.current, 1.0
        step = solve_transforms(moments, self.shrinkage, self.offset)
        h_step = np.zeros((self.V, 4, 4))
        h_step[:, :3], h_step[:, 3, 3] = step, 1.0
        self.current = median_gauge(np.einsum("vab,vbc->vac", h_step, h_cur)[:, :3])
        self.transforms.assign(self.current.reshape(-1).astype(np.float32))

    def numpy(self) -> np.ndarray:
        """[V,3,4] float32 per-view [A | c]."""
        return self.current.astype(np.float32).copy()
