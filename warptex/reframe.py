"""Views off as a whole, moved into their cameras (`OptimizeConfig.recentre_cameras`).

A generative model often draws a view a little off its camera: shifted, at another scale, or
turned in the image plane. The deformation grid can align such a target, but only by resampling
it, which blurs it. A camera can carry the same motion exactly: a render through a reframed
camera (`Cameras.reframed`: principal point, focal lengths, roll about the viewing axis) is the
view moved with no resampling. So where a view's grid is nearly one such similarity, the
similarity moves into the camera and out of the grid.

Here, on the host (a grid has at most a few thousand nodes a view):
- `fit_reframing`: each view's similarity (shift, zoom, roll about the principal point) closest
  to its grid's field, weighted by the coverage each node gathers;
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

_STEP = (1e-3, 1e-3, 1e-5, 1e-5)  # finite-difference steps of (shift x, shift y, log zoom, roll)
_ITERATIONS = 3  # Gauss-Newton steps: the map is nearly linear in its parameters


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


def _apply(maps: np.ndarray, points: np.ndarray) -> np.ndarray:
    """maps [V,2,3] applied to points [V,N,2] or [N,2]."""
    if points.ndim == 2:
        points = np.broadcast_to(points, (len(maps),) + points.shape)
    return np.einsum("vij,vnj->vni", maps[:, :, :2], points) + maps[:, None, :, 2]


def _reframed(cameras: Cameras, params: np.ndarray) -> Cameras:
    return cameras.reframed(params[:, :2], np.exp(params[:, 2]), params[:, 3])


def weighted_rms(vectors: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """[V] RMS length of vectors [V,N,2] under weights [V,N]."""
    total = np.maximum(weights.sum(1), 1e-12)
    return np.sqrt(((vectors ** 2).sum(-1) * weights).sum(1) / total)


def fit_reframing(cameras: Cameras, offsets: np.ndarray, weights: np.ndarray, free: int = 4):
    """Each view's reframing that best carries its grid (offsets [V,g,g,2], node weights
    [V,g,g]): a shift alone (free = 2, what recentring uses) or a shift, zoom and roll (4: a
    grid's noise and an elastic warp's local stretch read as zoom and roll there, and moving
    them into the cameras measured -1.8 to +2.1 dB on views drawn zoomed, docs/results/session10).
    Returns (the reframed
    cameras, the map m [V,2,3] from these cameras' pixels to theirs, the RMS distance the nodes'
    content moves [V], the RMS residual the grid would keep [V])."""
    V, g = offsets.shape[:2]
    x = node_positions(cameras.height, cameras.width, g).reshape(-1, 2)
    goal = x[None] + np.asarray(offsets, np.float64).reshape(V, -1, 2)
    w = np.asarray(weights, np.float64).reshape(V, -1)
    params = np.zeros((V, 4))
    for _ in range(_ITERATIONS):
        base = _apply(cameras.image_map(_reframed(cameras, params)), x)
        residual = (base - goal).reshape(V, -1)
        jacobian = np.empty(residual.shape + (free,))
        for k, h in enumerate(_STEP[:free]):
            probe = params.copy()
            probe[:, k] += h
            jacobian[..., k] = ((_apply(cameras.image_map(_reframed(cameras, probe)), x) - base).reshape(V, -1)) / h
        ww = np.repeat(w, 2, axis=1)
        normal = np.einsum("vnk,vn,vnl->vkl", jacobian, ww, jacobian) + 1e-9 * np.eye(free)
        params[:, :free] = params[:, :free] - np.linalg.solve(normal, np.einsum("vnk,vn,vn->vk", jacobian, ww, residual)[..., None])[..., 0]
    moved = _reframed(cameras, params)
    m = cameras.image_map(moved)
    landed = _apply(m, x)
    return moved, m, weighted_rms(landed - x[None], w), weighted_rms(landed - goal, w)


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

SILHOUETTE_ROUNDS = 3  # moment matches, each from the coverage at the last reframing
SILHOUETTE_CLEAR = 0.5  # a view moves only if its silhouette mismatch falls to this fraction
SILHOUETTE_MIN_ANISOTROPY = 0.1  # rounder outlines carry no roll
# Beyond these a mask is not the same object drawn a little off (a mask of the whole frame, a
# crop): leave the view to the grids.
SILHOUETTE_MAX_LOG_ZOOM = 0.2
SILHOUETTE_MAX_ROLL = 0.2  # radians
SILHOUETTE_MAX_SHIFT = 0.1  # of the image's larger side


def _moments(weights: np.ndarray):
    """Area, centroid (x, y) and central second moments (xx, yy, xy) of weights [H,W]."""
    H, W = weights.shape
    area = weights.sum()
    ys, xs = np.arange(H, dtype=np.float64), np.arange(W, dtype=np.float64)
    by_column, by_row = weights.sum(0), weights.sum(1)
    mx, my = (by_column @ xs) / area, (by_row @ ys) / area
    dx, dy = xs - mx, ys - my
    xx, yy = (by_column @ dx ** 2) / area, (by_row @ dy ** 2) / area
    xy = (dy @ weights @ dx) / area
    return area, np.array([mx, my]), np.array([xx, yy, xy])


def moment_reframing(cameras: Cameras, coverage: np.ndarray, masks: np.ndarray, similarity: bool = True):
    """Each view's similarity (shift [V,2], zoom [V], roll [V]) about its principal point that
    takes the rendered silhouette (coverage [V,H,W]) onto the target's (masks [V,H,W]) by their
    moments: the areas give the zoom, the principal axes the roll (none for round outlines),
    the centroids the shift. A reframed camera draws the same silhouette moved by exactly such a
    similarity, so on a target drawn off its camera this is exact up to the frame's edges (hence
    a few rounds). With `similarity` False only the centroids move (a shift). Views whose
    estimate is out of range get (0, 1, 0)."""
    V, H, W = coverage.shape
    shift, zoom, roll = np.zeros((V, 2)), np.ones(V), np.zeros(V)
    for v in range(V):
        a, b = np.asarray(coverage[v], np.float64), np.asarray(masks[v], np.float64)
        if a.sum() < 1 or b.sum() < 1:
            continue
        area_a, mean_a, m_a = _moments(a)
        area_b, mean_b, m_b = _moments(b)
        if not similarity:
            t = mean_b - mean_a
            if np.linalg.norm(t) <= SILHOUETTE_MAX_SHIFT * max(H, W):
                shift[v] = t
            continue
        z = np.sqrt(area_b / area_a)
        turn = 0.0
        anisotropy = min(np.hypot(m[0] - m[1], 2 * m[2]) / max(m[0] + m[1], 1e-12) for m in (m_a, m_b))
        if anisotropy >= SILHOUETTE_MIN_ANISOTROPY:
            axis = lambda m: 0.5 * np.arctan2(2 * m[2], m[0] - m[1])
            turn = (axis(m_b) - axis(m_a) + np.pi / 2) % np.pi - np.pi / 2
        c = np.array([cameras.cx[v], cameras.cy[v]], np.float64) - 0.5
        R = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        t = (mean_b - mean_a) + (mean_a - c) - z * R @ (mean_a - c)
        if (abs(np.log(z)) > SILHOUETTE_MAX_LOG_ZOOM or abs(turn) > SILHOUETTE_MAX_ROLL
                or np.linalg.norm(t) > SILHOUETTE_MAX_SHIFT * max(H, W)):
            continue
        shift[v], zoom[v], roll[v] = t, z, turn
    return shift, zoom, roll


def _mismatch(coverage: np.ndarray, masks: np.ndarray) -> np.ndarray:
    return np.abs(np.asarray(coverage, np.float64) - masks).sum((1, 2))


def fit_silhouettes(coverage_of, cameras: Cameras, masks: np.ndarray, similarity: bool = False):
    """Reframe each view whose target silhouette (masks [V,H,W]) is the rendered one shifted (with
    `similarity`: also zoomed and turned): `coverage_of(cameras)` [V,H,W] is the engine's
    coverage. A view moves only where that clearly explains the mismatch (to SILHOUETTE_CLEAR of
    it): an elastic warp, a hallucinated shape or a mask of the whole frame leave their views to
    the grids. Returns the cameras (the given object itself where no view moved).

    Why a shift alone by default: a matte eroded or dilated by a pixel (background removal often
    is) reads as a zoom of a few percent on a roundish outline, and moves each of its pixels by
    up to a pixel. Measured (bundled asset, quick size, clean colours with the mask eroded /
    dilated by 1 px): 30.85 / 30.72 dB with the zoom against 44.51 / 85.01 without. The
    centroid, and so the shift, barely moves under an erosion."""
    masks = np.clip(np.asarray(masks, np.float64), 0.0, 1.0)
    before = coverage_of(cameras)
    start = _mismatch(before, masks)
    current, coverage = cameras, before
    for _ in range(SILHOUETTE_ROUNDS):
        shift, zoom, roll = moment_reframing(current, coverage, masks, similarity)
        if not (shift.any() or (zoom != 1).any() or roll.any()):
            break
        current = current.reframed(shift, zoom, roll)
        coverage = coverage_of(current)
    move = (_mismatch(coverage, masks) <= SILHOUETTE_CLEAR * start) & (start > 0)
    if current is cameras or not move.any():
        return cameras
    keep = lambda a, b: np.where(move.reshape((-1,) + (1,) * (np.ndim(a) - 1)), a, b)
    return Cameras(keep(current.camera_to_world, cameras.camera_to_world), keep(current.fx, cameras.fx),
                   keep(current.fy, cameras.fy), keep(current.cx, cameras.cx), keep(current.cy, cameras.cy),
                   cameras.width, cameras.height, cameras.near, cameras.far)
