"""The erosion the target mattes share: background removal leaves every view's matte eroded or
dilated by about the same pixel or so. The grids' outline comparison (the target and the
rendering over black, config.grid_outline_blur and the coarse levels) reads such an edge as a
warp; this module measures the erosion and moves a matte's edge by it (moved_mattes): the
rendering's coverage eroded alike where the targets are eroded (their colours, premultiplied by
the alpha, lost the edge too), the targets' matte moved back where they are dilated (a ring of
background is cut away).

Why one value for all the views: an elastic warp also moves each view's outline along its normal
on average (its divergence), by a random amount and sign per view; a matting tool erodes all the
views alike. The views' median, kept only where it stands out from their spread, is the tool's,
and an elastic warp's is left to the grids. Measured (quick size, CPU, multiphase from flat,
train PSNR; docs/results/session11/experiments/): with one erosion per view the bundled asset's
elastic 4 px row lost 0.35 dB against no correction, with the views' median 0.11; with the
significance and agreement gates no elastic or misaligned benchmark case gets one.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from .kernels import matte as kernels
from .reframe import outline_gradients
from .silhouettes import as_silhouettes

MATTE_BLUR = 1.0
"""Pixels (of the views shrunk to at most SILHOUETTE_FIT_SIDE) the outlines are blurred by for the fit."""
MATTE_MIN_PX = 0.05
"""A shared erosion below this many pixels is left alone."""
MATTE_SIGNIFICANCE = 3.0
"""The views' median erosion counts only beyond this many standard errors of their spread."""
MATTE_AGREEMENT = 2.0 / 3.0
"""At least this share of the views must be within MATTE_TOLERANCE of the median: a round
outline zoomed in on some views and out on others reads as erosions of either sign, clustered
(the bundled asset, views drawn zoomed by 4 px: -1.9 on 5 views, +1.9 on 7), whose median a
spread from the MAD alone took for a shared erosion (zoomed 4 px: 29.65 -> 22.05 dB)."""
MATTE_TOLERANCE = (0.3, 0.5)
"""(pixels, fraction of the median): how near the median a view's erosion agrees with it."""
MATTE_MAX_PX = 3.0
"""Erosions beyond this are not a matte's edge: left alone (and the kernel's window stays small)."""


def outline_erosions(coverage, masks, blur: float = MATTE_BLUR) -> np.ndarray:
    """[V] each view's erosion of the target's outline against the rendered one, in pixels
    (negative: the target's silhouette is smaller), by least squares on the blurred outlines with
    a shift: B(y) ~ A(y) - grad A . t + e |grad A| (reframe.boundary_reframing's model without
    zoom and roll). `coverage` and `masks`: [V,H,W] or their Silhouettes. Views without an
    outline get 0."""
    coverage, masks = as_silhouettes(coverage), as_silhouettes(masks)
    out = np.zeros(len(coverage))
    for v in range(len(coverage)):
        outline = outline_gradients(coverage.shrunk[v], masks.shrunk[v], blur)
        if outline is None:
            continue
        ax, ay, residual, _ = outline
        design = np.stack([-ax, -ay, np.hypot(ax, ay)], axis=1)
        out[v] = np.linalg.lstsq(design, residual, rcond=None)[0][2] * coverage.factor
    return out


def shared_erosion(erosions: np.ndarray) -> float:
    """The views' common erosion: their median where it is at least MATTE_MIN_PX, at most
    MATTE_MAX_PX and MATTE_SIGNIFICANCE standard errors of their spread (1.4826 MAD / sqrt V)
    from 0, and MATTE_AGREEMENT of the views agree with it; else 0."""
    e = np.asarray(erosions, np.float64)
    if e.size == 0:
        return 0.0
    median = float(np.median(e))
    spread = 1.4826 * float(np.median(np.abs(e - median)))
    standard_error = spread / np.sqrt(e.size)
    if not MATTE_MIN_PX <= abs(median) <= MATTE_MAX_PX or abs(median) < MATTE_SIGNIFICANCE * standard_error:
        return 0.0
    near = np.abs(e - median) <= max(MATTE_TOLERANCE[0], MATTE_TOLERANCE[1] * abs(median))
    return median if near.mean() >= MATTE_AGREEMENT else 0.0


def moved_mattes(mask: wp.array, grow: float, height: int, width: int, device) -> wp.array:
    """[P] the mattes (or coverage) with their edge moved `grow` pixels outward
    (kernels/matte.move_mask_edge)."""
    radius = int(np.ceil(abs(grow))) + 2
    out = wp.empty_like(mask)
    wp.launch(kernels.move_mask_edge, dim=mask.shape[0], device=device,
              inputs=[mask, float(grow), radius, height, width], outputs=[out])
    return out
