"""Distrust spread in image space (`OptimizeConfig.uncertainty_spread`, opt-in): each view's
log-variance raised to its own masked box mean (kernels/spread.py has why). The numpy
reference is `spread_reference`."""
from __future__ import annotations

import numpy as np
import warp as wp
from scipy import ndimage

from .errors import WarptexError
from .kernels import spread as spread_kernels


def spread_distrust(s: wp.array, material: wp.array, height: int, width: int, window: int) -> None:
    """s (flat [V*H*W] float32, in place) <- max(s, the mean of s over the covered pixels
    (material >= 0) of the window x window square around each covered pixel; borders reflect)."""
    radius = window // 2
    if radius >= min(height, width):
        raise WarptexError(f"uncertainty_spread {window} is wider than the {width} x {height} views")
    n, device = s.shape[0], s.device
    a, b = wp.empty(n, dtype=float, device=device), wp.empty(n, dtype=float, device=device)
    wp.launch(spread_kernels.row_sums, dim=n, device=device, inputs=[s, material, height, width, radius],
              outputs=[a, b])
    wp.launch(spread_kernels.raise_to_column_mean, dim=n, device=device,
              inputs=[a, b, material, height, width, radius], outputs=[s])


def spread_reference(s: np.ndarray, covered: np.ndarray, window: int) -> np.ndarray:
    """numpy spread_distrust on [V, H, W] arrays (float64): scipy's uniform_filter, mode reflect."""
    out = np.array(s, np.float64)
    for v in range(out.shape[0]):
        num = ndimage.uniform_filter(np.where(covered[v], out[v], 0.0), window, mode="reflect")
        den = ndimage.uniform_filter(covered[v].astype(np.float64), window, mode="reflect")
        mean = np.where(den > 0, num / np.where(den > 0, den, 1.0), out[v])
        out[v] = np.where(covered[v], np.maximum(out[v], mean), out[v])
    return out
