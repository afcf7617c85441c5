"""A start for the per-view colour maps from the targets alone (`OptimizeConfig.colour_init`
"overlap"), before the texture holds anything.

Until the maps are first fitted (`colour_start`), a view with an exposure or colour cast pulls
the texture toward its cast, and its pixels weigh as outliers; the first fits, made while the
texture is still far off, then start from there. Measured on Suzanne (draw 2 of the standard
corruption, exposure casts in a third of the views, quick size): maps started at the casts'
exact inverses end at 45.29 dB, the identity start at 38.80 (docs/results/session21/
experiments/results.txt items 6 and 9).

The views see the same surface through the uv map: each view's target colours are averaged per
cell of the texture (material, and a `cells` x `cells` grid of its uv square, as fine as the
views' pixels go: `cells_for`), and in the cells that at least `min_views` views see, each
view's colour is compared with the cells' median over the views. Coarse cells mix the shading
and detail inside them, which views see differently: on Suzanne's clean targets (quick size)
32 cells a side gave uncast views gains up to 0.109 off in log units, 128 at most 0.008. A
view's gain per channel is the median over its shared cells of log(consensus / own colour): a
median of ratios, so hallucinated boxes and misregistered edges (a few cells,
far off) do not pull it, and a view's content does not either (a view's mean colour is mostly
which part of the object it sees: a start from it cost Spot 6 dB, results.txt item 8). The maps are
diagonal (exposure, white balance); a hue cast gets its cross terms from the refits.

Larger views are sampled on a grid of every `sample_stride`-th pixel, down to about 128 pixels
a side, the density at which the start was measured (the quick size's 128^2 views and 128 cells
a side): the samples are gathered on the device and only they come back (at 36 x 1024^2 about
19 MB instead of 1.2 GB), and the host's part then takes the same time at any view size.
"""
from __future__ import annotations

import numpy as np
import warp as wp

from .colour import _IDENTITY, median_gauge


SAMPLE_SIDE = 128


def sample_stride(height: int, width: int, side: int | None = None) -> int:
    """Every how many pixels (in x and in y) the start samples the views: 1 up to `side`
    (SAMPLE_SIDE) pixels a side (every pixel, as measured), then the smallest stride that brings
    the side to at most `side`."""
    side = SAMPLE_SIDE if side is None else side
    return max(1, int(np.ceil(np.sqrt(height * width) / side)))


def sampled_views(a, views: int, height: int, width: int, stride: int, *shape) -> np.ndarray:
    """[V, samples, *shape] host copy of every `stride`-th pixel (in x and y) of a flat per-pixel
    array (a Warp array of V*H*W elements, or anything numpy reads as one). A Warp array's strided
    view is copied on its device, so only the samples are read back."""
    if isinstance(a, wp.array):
        a = (wp.clone(a.reshape((views, height, width))[:, ::stride, ::stride]) if stride > 1 else a).numpy()
    else:  # an engine's host array, or another array type that converts itself (.numpy())
        a = np.asarray(a.numpy() if hasattr(a, "numpy") else a).reshape(views, height, width, *shape)
        a = a[:, ::stride, ::stride]
    return np.asarray(a).reshape(views, -1, *shape)


def nanmedian(x: np.ndarray, axis: int) -> np.ndarray:
    """np.nanmedian's values (NaN where a slice has none) from one sort: numpy's own takes a
    masked-array path for short axes that cost 1.2 s for 36 views x 65k cells."""
    x = np.moveaxis(np.asarray(x, np.float64), axis, 0)
    n = np.isfinite(x).sum(0)
    s = np.sort(x, 0)  # NaN sorts last
    lo = np.take_along_axis(s, np.maximum((n - 1) // 2, 0)[None], 0)[0]
    hi = np.take_along_axis(s, np.maximum(n // 2, 0)[None], 0)[0]
    return np.where(n > 0, (lo + hi) / 2, np.nan)


def cells_for(height: int, width: int) -> int:
    """Cells per side of the uv square: the power of two nearest below the views' side (about a
    pixel's footprint), between 8 and 512 (the per-view table is V x cells^2 x 3 floats)."""
    return int(min(512, max(8, 2 ** int(np.floor(np.log2(max(np.sqrt(height * width), 1.0)))))))


def cell_colours(uv: np.ndarray, material: np.ndarray, valid: np.ndarray, target: np.ndarray, cells: int,
                 materials: int, min_pixels: int = 1) -> np.ndarray:
    """[V, materials*cells^2, 3] mean target colour of each view in each texture cell (NaN where
    the view has fewer than `min_pixels` valid pixels there). uv [V,P,2] (wrapped into [0, 1)),
    material [V,P] (-1: background), valid [V,P] bool, target [V,P,3]."""
    V = uv.shape[0]
    n_cells = max(materials, 1) * cells * cells
    frac = np.mod(uv, 1.0)
    ix = np.clip((frac[..., 0] * cells).astype(np.int64), 0, cells - 1)
    iy = np.clip((frac[..., 1] * cells).astype(np.int64), 0, cells - 1)
    # One table for all views: cell c of view v is entry v * n_cells + c.
    index = ((np.maximum(material, 0).astype(np.int64) * cells + iy) * cells + ix) + np.arange(V)[:, None] * n_cells
    ok = valid & (material >= 0)
    c = index[ok]
    count = np.bincount(c, minlength=V * n_cells)
    sums = np.stack([np.bincount(c, np.asarray(target[..., k][ok], np.float64), minlength=V * n_cells)
                     for k in range(3)], -1)
    out = np.full((V * n_cells, 3), np.nan)
    seen = count >= min_pixels
    out[seen] = sums[seen] / count[seen, None]
    return out.reshape(V, n_cells, 3)


def overlap_gains(colours: np.ndarray, min_views: int = 3, min_cells: int = 8, floor: float = 1e-4,
                  max_chroma: float = np.inf) -> np.ndarray:
    """[V,3] per-view, per-channel gains that bring each view's cell colours to the cells' median
    over the views (the median log ratio over the view's shared cells); 1 for a view with fewer
    than `min_cells` shared cells. Colours below `floor` (black, clipped) are left out. A view
    whose gains lie more than `max_chroma` apart (largest over smallest) keeps only their
    geometric mean: such gains are a hue cast's, not a white balance's
    (OptimizeConfig.colour_init_max_chroma)."""
    V = colours.shape[0]
    seen = np.isfinite(colours).all(-1)
    shared = seen.sum(0) >= min_views
    gains = np.ones((V, 3))
    if not shared.any():
        return gains
    consensus = nanmedian(np.where(seen[..., None], colours, np.nan)[:, shared], 0)  # [S,3]
    own = colours[:, shared]  # [V,S,3]
    ok = seen[:, shared] & (own > floor).all(-1) & (consensus > floor).all(-1)[None]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(ok[..., None], np.log(consensus)[None] - np.log(own), np.nan)
    enough = ok.sum(1) >= min_cells
    gains[enough] = np.exp(nanmedian(ratio[enough], 1))
    far = gains.max(1) > max_chroma * gains.min(1)
    gains[far] = np.exp(np.log(gains[far]).mean(1))[:, None]
    return gains


def overlap_maps(uv, material, valid, target, materials: int, cells: int, max_chroma: float = np.inf) -> np.ndarray:
    """[V,3,4] diagonal per-view maps [diag(gains) | 0] from the views' overlap, with the views'
    median map factored out (colour.median_gauge), as ViewColourTransforms holds them."""
    gains = overlap_gains(cell_colours(uv, material, valid, target, cells, materials), max_chroma=max_chroma)
    maps = np.repeat(_IDENTITY[None], len(gains), 0)
    maps[:, np.arange(3), np.arange(3)] = gains
    return median_gauge(maps)
