"""Views off as a whole, moved into their cameras (`OptimizeConfig.recentre_cameras`).

A generative model often draws a view a little off its camera: shifted, at another scale, or
turned in the image plane. The deformation grid can align such a target, but only by resampling
it, which blurs it. A camera can carry the same motion exactly: a render through a reframed
camera (`Cameras.reframed`: principal point, focal lengths, roll about the viewing axis) is the
view moved with no resampling. So where a view's grid is nearly one such similarity, the
similarity moves into the camera and out of the grid.

Here, on the host (a grid has at most a few thousand nodes a view):
- `fit_shift`: recentring's shift, each view's grid field's mean weighted by the coverage each
  node gathers;
- `carry_offsets`: the grid of the same alignment under the reframed camera.

Grid convention (kernels/deformation.py): node offsets u in target pixels; the warped target at
pixel x reads the target at x + u(x). Content at x under one camera lands at m(x) under the
other (`Cameras.image_map`), so a grid that carried x -> x + u(x) before carries
y -> m^-1(y) + u(m^-1(y)) after: u'(y) = u(m^-1(y)) + m^-1(y) - y.
"""
from __future__ import annotations

import numpy as np

from .cameras import Cameras
from .deformation import _axis_weights
from .silhouettes import Silhouettes, as_silhouettes

def node_positions(height: int, width: int, g: int) -> np.ndarray:
    """[g,g,2] (x, y) pixel-index positions of the nodes ('align corners')."""
    xs = np.arange(g) * (width - 1) / max(g - 1, 1) if g > 1 else np.zeros(1)
    ys = np.arange(g) * (height - 1) / max(g - 1, 1) if g > 1 else np.zeros(1)
    return np.stack(np.meshgrid(xs, ys), axis=-1)


def node_weights(coverage: np.ndarray, g: int) -> np.ndarray:
    """[V,g,g] the coverage [V,H,W] each node gathers through its bilinear weights."""
    V, H, W = coverage.shape
    ay, ax = _axis_weights(H, g), _axis_weights(W, g)
    return np.einsum("hi,vhw,wj->vij", ay, np.asarray(coverage, np.float64), ax, optimize=True)


def apply_maps(maps: np.ndarray, points: np.ndarray) -> np.ndarray:
    """maps [V,2,3] applied to points [V,N,2] or [N,2]."""
    if points.ndim == 2:
        points = np.broadcast_to(points, (len(maps),) + points.shape)
    return np.einsum("vij,vnj->vni", maps[:, :, :2], points) + maps[:, None, :, 2]


def weighted_rms(vectors: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """[V] RMS length of vectors [V,N,2] under weights [V,N]."""
    total = np.maximum(weights.sum(1), 1e-12)
    return np.sqrt(((vectors ** 2).sum(-1) * weights).sum(1) / total)


def fit_shift(cameras: Cameras, caller: Cameras, offsets: np.ndarray, weights: np.ndarray):
    """Recentring's move: each view's grid (offsets [V,g,g,2], node weights [V,g,g]) as one shift,
    its weighted mean (the field is bilinear in the nodes, so over the pixels too). Returns (the
    cameras shifted by it, its length [V], the RMS the grid keeps about it [V], the RMS distance
    the nodes' content would then sit from where the `caller`'s cameras draw it [V]: all the
    cameras carry, a reframing on the silhouettes included). A grid's noise and an elastic warp's
    local stretch read as zoom and roll, and moving those into the cameras measured -1.8 to +2.1
    dB on views drawn zoomed (docs/results/session10): a shift alone."""
    V, g = offsets.shape[:2]
    u = np.asarray(offsets, np.float64).reshape(V, -1, 2)
    w = np.asarray(weights, np.float64).reshape(V, -1)
    mean = (u * w[..., None]).sum(1) / np.maximum(w.sum(1), 1e-12)[:, None]
    moved = cameras.reframed(mean)
    x = node_positions(cameras.height, cameras.width, g).reshape(-1, 2)
    carried = weighted_rms(apply_maps(caller.image_map(moved), x) - x[None], w)
    return moved, np.linalg.norm(mean, axis=1), weighted_rms(u - mean[:, None], w), carried


def _bilinear(field: np.ndarray, points: np.ndarray, height: int, width: int) -> np.ndarray:
    """A node grid field [g,g,2] ('align corners') at pixel points [N,2]; beyond the outer nodes
    the border cells' bilinear form goes on linearly, so an affine field stays exactly affine
    (a node carried from outside the image: zoomed out, or turned)."""
    g = field.shape[0]
    if g == 1:
        return np.broadcast_to(field[0, 0], points.shape).copy()
    gx = points[:, 0] * (g - 1) / max(width - 1, 1)
    gy = points[:, 1] * (g - 1) / max(height - 1, 1)
    j0 = np.clip(np.floor(gx).astype(int), 0, g - 2)
    i0 = np.clip(np.floor(gy).astype(int), 0, g - 2)
    fx, fy = (gx - j0)[:, None], (gy - i0)[:, None]
    top = field[i0, j0] * (1 - fx) + field[i0, j0 + 1] * fx
    bottom = field[i0 + 1, j0] * (1 - fx) + field[i0 + 1, j0 + 1] * fx
    return top * (1 - fy) + bottom * fy


def carry_offsets(offsets: np.ndarray, maps: np.ndarray, height: int, width: int) -> np.ndarray:
    """The grids [V,g,g,2] of the same alignment after each view's content moved by maps [V,2,3]
    (x -> m(x)): u'(y) = u(m^-1(y)) + m^-1(y) - y at every node. Views whose map is the identity
    keep their offsets bit for bit."""
    V, g = offsets.shape[:2]
    y = node_positions(height, width, g).reshape(-1, 2)
    out = np.array(offsets, np.float32, copy=True)
    identity = np.eye(2, 3)
    for v in range(V):
        if np.array_equal(maps[v], identity):
            continue
        linear = np.linalg.inv(maps[v][:, :2])
        back = (y - maps[v][:, 2]) @ linear.T  # m^-1(y)
        u = _bilinear(np.asarray(offsets[v], np.float64), back, height, width)
        out[v] = (u + back - y).reshape(g, g, 2)
    return out


def inverse_maps(maps: np.ndarray) -> np.ndarray:
    """[V,2,3] the inverse of each affine map [V,2,3]."""
    linear = np.linalg.inv(maps[:, :, :2])
    return np.concatenate([linear, -np.einsum("vij,vj->vi", linear, maps[:, :, 2])[..., None]], axis=2)


def reframing_of(before: Cameras, after: Cameras) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(shift [V,2] px, zoom [V], roll [V] radians) with after = before.reframed(shift, zoom, roll)."""
    shift = np.stack([after.cx - before.cx, after.cy - before.cy], axis=1).astype(np.float64)
    zoom = after.fx.astype(np.float64) / before.fx
    relative = np.linalg.inv(before.camera_to_world[:, :3, :3].astype(np.float64)) @ after.camera_to_world[:, :3, :3]
    roll = np.arctan2(relative[:, 1, 0], relative[:, 0, 0])
    roll[np.all(before.camera_to_world == after.camera_to_world, axis=(1, 2))] = 0.0  # not inv's rounding
    return shift, zoom, roll


# ----------------------------------------------------------------------------------------------
# Before the fit: reframing on the silhouettes

SILHOUETTE_ROUNDS = 3  # centroid matches, each from the coverage at the last reframing
SILHOUETTE_CLEAR = 0.5  # a view moves only if its silhouette mismatch falls to this fraction
SILHOUETTE_CLEAR_SIMILARITY = 0.25  # and takes a zoom and roll only if they bring it to this one
# Beyond these a mask is not the same object drawn a little off (a mask of the whole frame, a
# crop): leave the view to the grids.
SILHOUETTE_MAX_LOG_ZOOM = 0.2
SILHOUETTE_MAX_ROLL = 0.2  # radians
SILHOUETTE_MAX_SHIFT = 0.1  # of the image's larger side


def centroid_shifts(coverage: Silhouettes, masks: Silhouettes) -> np.ndarray:
    """[V,2] the offset of each target silhouette's centroid from the rendered one's (both
    Silhouettes, or [V,H,W] arrays summarized on the host): a reframed
    camera draws the same silhouette moved, so for a shift this is exact up to the frame's edges
    (hence a few rounds). Views with an empty silhouette or an offset beyond
    SILHOUETTE_MAX_SHIFT get 0."""
    coverage, masks = as_silhouettes(coverage), as_silhouettes(masks)
    H, W = coverage.height, coverage.width
    empty = (coverage.mass < 1) | (masks.mass < 1)
    t = masks.moment / np.maximum(masks.mass, 1e-300)[:, None] - coverage.moment / np.maximum(coverage.mass, 1e-300)[:, None]
    far = np.linalg.norm(t, axis=1) > SILHOUETTE_MAX_SHIFT * max(H, W)
    return np.where((empty | far)[:, None], 0.0, t)


SILHOUETTE_BLURS = (3.0, 1.5, 1.0)  # pixels: the similarity rounds, coarse to fine
SILHOUETTE_MAX_INFLATION = 10.0  # a zoom or roll 90% spanned by the shift and erosion stays out


def outline_gradients(coverage: np.ndarray, mask: np.ndarray, blur: float):
    """One view's outlines for a least-squares fit B ~ A - grad A . d + ...: both shrunk
    silhouettes ([h,w], Silhouettes.shrunk) blurred by `blur` px, then on the band where the
    rendered one has a gradient, (grad A x, grad A y, B - A, the band [h,w] bool); None where the
    band has fewer than 16 pixels (no outline)."""
    from scipy.ndimage import gaussian_filter

    a, b = gaussian_filter(coverage, blur), gaussian_filter(mask, blur)
    gy, gx = np.gradient(a)
    band = np.hypot(gx, gy) > 1e-4
    if band.sum() < 16:
        return None
    return gx[band], gy[band], (b - a)[band], band


def boundary_reframing(cameras: Cameras, coverage: Silhouettes, masks: Silhouettes, blur: float):
    """Each view's shift, zoom and roll that take the rendered silhouette onto the target's (both
    Silhouettes, or [V,H,W] arrays), by
    one Gauss-Newton step on the blurred silhouettes, with an erosion of the outline (the
    silhouette grown or shrunk along its normal, as a matte's edge is) as a fifth, nuisance
    parameter: B(y) ~ A(y) - grad A . d(y) + e |grad A|, d(y) = t + k (y - c) + roll J (y - c).
    On an outline centred on the principal point and nearly round, a zoom and an erosion look the
    same (the zoom's column is spanned by the others: variance inflation above
    SILHOUETTE_MAX_INFLATION) and the zoom stays at 1 (the roll at 0, alike): only a shift moves.
    Returns (shift [V,2],
    zoom [V], roll [V])."""
    from .threads import in_threads

    coverage, masks = as_silhouettes(coverage), as_silhouettes(masks)
    V, h, w = coverage.shrunk.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    shift, zoom, roll = np.zeros((V, 2)), np.ones(V), np.zeros(V)
    # The views in threads (numpy releases the GIL): at 36 x 1024^2 the reframing's host work
    # took about 5 s on one core, a view at a time, where the whole optimization takes 6 s of GPU.
    for v, fitted in enumerate(in_threads(lambda v: _view_reframing(cameras, coverage.shrunk[v], masks.shrunk[v], v,
                                                                   blur, coverage.factor, xs, ys), V)):
        if fitted is not None:
            shift[v], zoom[v], roll[v] = fitted
    return shift, zoom, roll


def _view_reframing(cameras: Cameras, coverage: np.ndarray, mask: np.ndarray, v: int, blur: float, f: int,
                    xs: np.ndarray, ys: np.ndarray):
    """One view's (shift [2], zoom, roll) of `boundary_reframing` on its views shrunk by f, or None
    where it stays."""
    outline = outline_gradients(coverage, mask, blur)
    if outline is None:
        return None
    ax, ay, residual, band = outline
    # The principal point in the (shrunk) pixels' indices: full-size centre (i + 0.5) f - 0.5.
    dx, dy = xs[band] - (cameras.cx[v] / f - 0.5), ys[band] - (cameras.cy[v] / f - 0.5)
    design = np.stack([-ax, -ay, -(ax * dx + ay * dy), -(ay * dx - ax * dy), np.hypot(ax, ay)], axis=1)
    normal = design.T @ design
    try:
        inverse = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        return None
    p = inverse @ design.T @ residual
    # Variance inflation: how much of the zoom's (roll's) column the others, the erosion's
    # above all, already span. Beyond SILHOUETTE_MAX_INFLATION the outline cannot tell them.
    inflation = np.diag(inverse) * np.diag(normal)
    keep = [True, True, inflation[2] <= SILHOUETTE_MAX_INFLATION, inflation[3] <= SILHOUETTE_MAX_INFLATION, True]
    if not all(keep):  # refit without the parameters the outline cannot tell
        cols = np.flatnonzero(keep)
        sub = np.linalg.lstsq(design[:, cols], residual, rcond=None)[0]
        p = np.zeros(5)
        p[cols] = sub
    k, turn = p[2], p[3]
    if abs(np.log1p(k)) > SILHOUETTE_MAX_LOG_ZOOM or abs(turn) > SILHOUETTE_MAX_ROLL:
        return None
    return p[:2] * f, 1.0 + k, turn


def fit_silhouettes(coverage_of, cameras: Cameras, masks, similarity: bool = True):
    """Reframe each view whose target silhouette (masks [V,H,W], or their Silhouettes) is the
    rendered one shifted and, with `similarity`, zoomed and turned about the principal point:
    `coverage_of(cameras)` is the engine's coverage, [V,H,W] on the host, or its Silhouettes
    with the mismatch against the same masks (Silhouettes.of_device: nothing full-size comes
    back to the host). The centroids give the shift (a few rounds); then three
    Gauss-Newton rounds on the blurred outlines, coarse to fine (`boundary_reframing`), add the
    zoom and roll where the outline tells them from an erosion. A view moves only where that
    clearly explains the mismatch (to SILHOUETTE_CLEAR of it for the shift, to
    SILHOUETTE_CLEAR_SIMILARITY with a zoom and roll; else the shift alone): an elastic warp, a hallucinated
    shape, a matte eroded or dilated by a pixel, or a mask of the whole frame leave their views
    to the grids. Returns the cameras (the given object itself where no view moved).

    Why the erosion: a matte eroded or dilated by a pixel (background removal often is) reads as
    a zoom of a few percent on a roundish outline and moves each of its pixels by up to a pixel.
    Measured with a zoom from the silhouettes' areas and no erosion term (bundled asset, quick
    size, clean colours with the mask eroded / dilated by 1 px): 30.85 / 30.72 dB, against 47.13
    / 85.01 with the shift alone, and the same 47.13 / 85.01 with the erosion term."""
    if not isinstance(masks, Silhouettes):
        images, host_coverage = np.clip(np.asarray(masks, np.float64), 0.0, 1.0), coverage_of
        masks = Silhouettes.of_arrays(images)
        coverage_of = lambda c: Silhouettes.of_arrays(host_coverage(c), images)  # noqa: E731
    before = coverage_of(cameras)
    start = before.mismatch
    current, coverage = cameras, before
    for _ in range(SILHOUETTE_ROUNDS):
        shift = centroid_shifts(coverage, masks)
        if not shift.any():
            break
        current = current.reframed(shift)
        coverage = coverage_of(current)
    shifted = current
    moved = (coverage.mismatch <= SILHOUETTE_CLEAR * start) & (start > 0)
    out = select_views(moved, shifted, cameras)
    if similarity and (start > 0).any():  # the shift is near; zoom and roll where the outline tells them
        for blur in SILHOUETTE_BLURS:
            shift, zoom, roll = boundary_reframing(current, coverage, masks, blur)
            current = current.reframed(shift, zoom, roll)
            coverage = coverage_of(current)
        # Stricter than the shift's gate: a similarity also half-explains a few elastic warps'
        # masks (mismatch ratios down to 0.43-0.49 over 108 elastic views of 2-8 px on three
        # assets; shifts, turns and 2 px zooms 0-0.09, 8 px zooms up to 0.4), and with 0.5 those
        # views cost Suzanne's elastic 8 px row 2.1 dB (docs/results/session10/experiments).
        similar = (coverage.mismatch <= SILHOUETTE_CLEAR_SIMILARITY * start) & (start > 0)
        out = select_views(similar, current, out)
        moved |= similar
    return out if moved.any() else cameras


def select_views(use: np.ndarray, chosen: Cameras, others: Cameras) -> Cameras:
    """Cameras with `chosen`'s views where use [V] is True and `others`' elsewhere."""
    keep = lambda a, b: np.where(use.reshape((-1,) + (1,) * (np.ndim(a) - 1)), a, b)
    return Cameras(keep(chosen.camera_to_world, others.camera_to_world), keep(chosen.fx, others.fx),
                   keep(chosen.fy, others.fy), keep(chosen.cx, others.cx), keep(chosen.cy, others.cy),
                   chosen.width, chosen.height, chosen.near, chosen.far)
