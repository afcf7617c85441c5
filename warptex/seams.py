"""Texture-space helpers around UV islands: island masks, gutter dilation, unseen-texel fill and
per-texel view coverage.

Everything here is numpy on [Ht, Wt] / [Ht, Wt, C] images in the texel convention of
docs/architecture.md (texel centres at integers of `(u*Wt - 0.5, v*Ht - 0.5)`, row 0 on top, wrap).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .errors import WarptexError

MAX_FOOTPRINT_SUBSAMPLES = 8
"""A pixel whose footprint spans n texels is split into min(n, this)^2 subsamples per axis pair."""


# -- island mask ----------------------------------------------------------------------------------
def island_mask(scene, material: int, height: int, width: int, margin: float = 1.0,
                chunk: int = 1 << 18) -> np.ndarray:
    """bool [height, width]: texels whose centre lies inside a UV triangle of `material`, or within
    `margin` texels of one (each edge is pushed out by `margin`, a conservative rasterization).

    Only triangles with `scene.has_uv` count. UVs outside [0, 1) wrap. Vectorized over triangle
    bounding boxes in chunks of about `chunk` candidate texels (11.7k triangles at 1024^2: about
    0.6 s on 2 CPU cores).
    """
    if height <= 0 or width <= 0:
        raise WarptexError(f"island_mask: need a positive texture size, got {height}x{width}")
    select = (np.asarray(scene.material_ids) == material) & np.asarray(scene.has_uv, bool)
    mask = np.zeros((height, width), bool)
    uv = np.asarray(scene.uvs, np.float64)[select]  # [T,3,2]
    if len(uv) == 0:
        return mask
    p = np.empty_like(uv)
    p[..., 0] = uv[..., 0] * width - 0.5
    p[..., 1] = uv[..., 1] * height - 0.5
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    keep = np.abs(area2) > 1e-12
    a, b, c, area2 = a[keep], b[keep], c[keep], area2[keep]
    sign = np.sign(area2)
    # Edge i runs from vertex i to i+1; its inward unit normal, with the orientation made CCW.
    starts = np.stack([a, b, c], 1)  # [T,3,2]
    ends = np.stack([b, c, a], 1)
    edge = ends - starts
    length = np.maximum(np.linalg.norm(edge, axis=2), 1e-12)
    normal = np.stack([-edge[..., 1], edge[..., 0]], 2) * (sign[:, None, None] / length[..., None])
    offset = -(normal * starts).sum(2)  # n . p + offset >= -margin  <=>  inside the pushed-out edge
    starts, edge, length = starts.astype(np.float32), edge.astype(np.float32), length.astype(np.float32)
    normal, offset = normal.astype(np.float32), offset.astype(np.float32)
    lo = np.floor(np.minimum(np.minimum(a, b), c) - margin).astype(np.int64)
    hi = np.ceil(np.maximum(np.maximum(a, b), c) + margin).astype(np.int64)
    extent = hi - lo + 1  # [T,2] (x, y)
    counts = extent[:, 0] * extent[:, 1]
    cum = np.cumsum(counts)
    start = 0
    while start < len(counts):
        done = cum[start - 1] if start else 0
        stop = max(int(np.searchsorted(cum, done + chunk, side="right")), start + 1)
        cnt = counts[start:stop]
        tri = np.repeat(np.arange(start, stop), cnt)
        local = np.arange(int(cnt.sum()), dtype=np.int64) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        x = lo[tri, 0] + local % extent[tri, 0]
        y = lo[tri, 1] + local // extent[tri, 0]
        xf, yf = x.astype(np.float32), y.astype(np.float32)
        d = normal[tri, :, 0] * xf[:, None] + normal[tri, :, 1] * yf[:, None] + offset[tri]
        near = (d >= -margin).all(1)  # inside the triangle with its edges pushed out by margin
        inside = near & (d >= 0).all(1)
        # pushed-out edges overshoot at sharp corners: there, test the true distance to the edges
        rim = np.nonzero(near & ~inside)[0]
        if len(rim):
            px, py = xf[rim, None] - starts[tri[rim], :, 0], yf[rim, None] - starts[tri[rim], :, 1]
            ex, ey = edge[tri[rim], :, 0], edge[tri[rim], :, 1]
            t = np.clip((px * ex + py * ey) / (length[tri[rim]] ** 2), 0.0, 1.0)
            dist2 = ((px - t * ex) ** 2 + (py - t * ey) ** 2).min(1)
            inside[rim[dist2 <= margin * margin]] = True
        mask[y[inside] % height, x[inside] % width] = True
        start = stop
    return mask


# -- gutter dilation ------------------------------------------------------------------------------
def _neighbour_average(image: np.ndarray, valid: np.ndarray):
    """Mean of the valid 8-neighbours of every texel (no wrap), and how many there are."""
    w = valid.astype(np.float64)
    img = image.reshape(image.shape[0], image.shape[1], -1).astype(np.float64)
    kernel = np.ones((3, 3))
    kernel[1, 1] = 0.0
    count = ndimage.convolve(w, kernel, mode="constant")
    img = np.where(valid[..., None], img, 0.0)  # invalid texels may hold NaN: never multiply them in
    total = np.stack([ndimage.convolve(img[..., c], kernel, mode="constant") for c in range(img.shape[2])], -1)
    return total / np.maximum(count, 1e-12)[..., None], count


def dilate_gutter(image: np.ndarray, valid: np.ndarray, rings: int = 4) -> np.ndarray:
    """Fill the texels outside every UV island from the island borders outwards.

    image: [Ht, Wt, C] or [Ht, Wt] float; valid: [Ht, Wt] bool (inside an island, e.g.
    `island_mask`). The first `rings` rings around the islands take the average of their already
    filled 8-neighbours, one ring per pass (a smooth extension where bilinear and low mip levels
    read); every texel beyond takes the value of its nearest filled texel (Euclidean distance
    transform), so coarse mips average island colours, never background. Valid texels are
    returned unchanged; every output value lies within the range of the valid input values.
    A copy is returned; with no valid texel the image is returned unchanged.
    """
    image = np.asarray(image)
    valid = np.asarray(valid, bool)
    if valid.shape != image.shape[:2]:
        raise WarptexError(f"dilate_gutter: valid {valid.shape} does not match image {image.shape[:2]}")
    out = image.astype(np.float32, copy=True)
    if valid.all() or not valid.any():
        return out
    filled = valid.copy()
    flat = out.reshape(out.shape[0], out.shape[1], -1)
    for _ in range(max(int(rings), 0)):
        mean, count = _neighbour_average(flat, filled)
        ring = ~filled & (count > 0)
        if not ring.any():
            break
        flat[ring] = mean[ring]
        filled |= ring
    if not filled.all():
        _, (iy, ix) = ndimage.distance_transform_edt(~filled, return_indices=True)
        rest = ~filled
        flat[rest] = flat[iy[rest], ix[rest]]
    return out


# -- smooth fill of unseen texels -----------------------------------------------------------------
def _upsample_bilinear(coarse: np.ndarray, height: int, width: int) -> np.ndarray:
    """[h, w, C] -> [height, width, C]; fine texel i reads coarse coordinate (i + 0.5) / 2 - 0.5."""
    h, w = coarse.shape[:2]

    def axis(n_fine, n_coarse):
        t = np.clip((np.arange(n_fine) + 0.5) * (n_coarse / n_fine) - 0.5, 0, n_coarse - 1)
        i0 = np.floor(t).astype(np.int64)
        i1 = np.minimum(i0 + 1, n_coarse - 1)
        return i0, i1, (t - i0)

    y0, y1, fy = axis(height, h)
    x0, x1, fx = axis(width, w)
    fy, fx = fy[:, None, None], fx[None, :, None]
    top = coarse[y0][:, x0] * (1 - fx) + coarse[y0][:, x1] * fx
    bottom = coarse[y1][:, x0] * (1 - fx) + coarse[y1][:, x1] * fx
    return top * (1 - fy) + bottom * fy


def _pull_push(values: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Gortler-style pull-push: weights clamped to 1 per level, bilinear push. [H,W,C], [H,W]."""
    h, w = weight.shape
    if h == 1 and w == 1 or weight.min() >= 1.0:
        return values
    # pull: 2x2 box sums (odd sizes: the last row/column is padded by zero weight)
    ph, pw = h + h % 2, w + w % 2
    wv = np.zeros((ph, pw)); wv[:h, :w] = weight
    cv = np.zeros((ph, pw, values.shape[2])); cv[:h, :w] = values * weight[..., None]
    w2 = wv.reshape(ph // 2, 2, pw // 2, 2).sum((1, 3))
    c2 = cv.reshape(ph // 2, 2, pw // 2, 2, -1).sum((1, 3))
    v2 = c2 / np.maximum(w2, 1e-12)[..., None]
    coarse = _pull_push(v2, np.minimum(w2, 1.0))
    up = _upsample_bilinear(coarse, h, w)
    return values * weight[..., None] + up * (1.0 - weight[..., None])


def fill_unseen(image: np.ndarray, seen: np.ndarray, smooth_iterations: int = 16) -> np.ndarray:
    """Smoothly fill texels that no view saw from the seen ones (pull-push, then a few Jacobi
    steps of the Laplace equation on the unseen texels: a harmonic-ish interpolation).

    image: [Ht, Wt, C] or [Ht, Wt]; seen: [Ht, Wt] bool. Seen texels are unchanged; unseen values
    are convex combinations of seen ones, so they stay within the seen range. Returns a copy.
    """
    image = np.asarray(image)
    seen = np.asarray(seen, bool)
    if seen.shape != image.shape[:2]:
        raise WarptexError(f"fill_unseen: seen {seen.shape} does not match image {image.shape[:2]}")
    out = image.astype(np.float32, copy=True)
    if seen.all() or not seen.any():
        return out
    flat = image.reshape(image.shape[0], image.shape[1], -1).astype(np.float64)
    filled = _pull_push(np.where(seen[..., None], flat, 0.0), seen.astype(np.float64))
    unseen = ~seen
    everywhere = np.ones_like(seen)
    for _ in range(max(int(smooth_iterations), 0)):
        mean, _ = _neighbour_average(filled, everywhere)
        filled[unseen] = mean[unseen]
    filled[seen] = flat[seen]
    return filled.reshape(out.shape).astype(np.float32)


# -- per-texel view coverage ----------------------------------------------------------------------
def footprint_samples(uv: np.ndarray, uv_dx: np.ndarray, uv_dy: np.ndarray, width: int, height: int,
                      max_subsamples: int = MAX_FOOTPRINT_SUBSAMPLES):
    """Split each pixel's UV footprint (the parallelogram uv + a*uv_dx + b*uv_dy, a, b in
    [-1/2, 1/2]) into n x n subsamples, n = ceil(footprint side in texels) clamped to
    [1, max_subsamples], so minified pixels reach every texel they cover.

    uv, uv_dx, uv_dy: [N, 2]. Returns (pixel [S] int64 index into the N pixels, x [S], y [S]
    continuous texel coordinates, weight [S] = 1/n^2 so each pixel's subsamples sum to 1).
    """
    scale = np.array([width, height], np.float64)
    dx = np.asarray(uv_dx, np.float64) * scale
    dy = np.asarray(uv_dy, np.float64) * scale
    centre = np.asarray(uv, np.float64) * scale - 0.5
    side = np.maximum(np.linalg.norm(dx, axis=1), np.linalg.norm(dy, axis=1))
    n = np.clip(np.ceil(side - 1e-6), 1, max_subsamples).astype(np.int64)
    pix, xs, ys, ws = [], [], [], []
    for k in np.unique(n):
        idx = np.nonzero(n == k)[0]
        t = (np.arange(k) + 0.5) / k - 0.5
        a, b = np.meshgrid(t, t, indexing="xy")
        a, b = a.reshape(-1), b.reshape(-1)
        pos = centre[idx, None, :] + a[None, :, None] * dx[idx, None, :] + b[None, :, None] * dy[idx, None, :]
        pix.append(np.repeat(idx, k * k))
        xs.append(pos[..., 0].reshape(-1))
        ys.append(pos[..., 1].reshape(-1))
        ws.append(np.full(len(idx) * k * k, 1.0 / (k * k)))
    if not pix:
        empty = np.zeros(0)
        return np.zeros(0, np.int64), empty, empty, empty
    return np.concatenate(pix), np.concatenate(xs), np.concatenate(ys), np.concatenate(ws)


def bilinear_taps(x: np.ndarray, y: np.ndarray, width: int, height: int):
    """The 4 bilinear taps (wrap addressing) of continuous texel coordinates: (texel index [4, S]
    into y*width + x, weight [4, S])."""
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    xi = np.stack([x0, x0 + 1, x0, x0 + 1]) % width
    yi = np.stack([y0, y0, y0 + 1, y0 + 1]) % height
    w = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy])
    return yi * width + xi, w


def texel_coverage(engine, cameras, layout, material: int) -> np.ndarray:
    """int32 [Ht, Wt]: in how many distinct views of `cameras` each texel of `material`'s map
    (`layout`, a MapLayout) is seen: the texel nearest to some subsample of the footprint of a
    pixel showing that material (`footprint_samples`). Uses only `engine.uv_map(cameras)`.
    """
    if layout.offsets[material] < 0:
        raise WarptexError(f"texel_coverage: material {material} has no {layout.name} map")
    width, height = int(layout.widths[material]), int(layout.heights[material])
    uvm = engine.uv_map(cameras)
    mat = uvm.material.numpy().reshape(uvm.views, -1)
    uv = uvm.uv.numpy().reshape(uvm.views, -1, 2)
    uv_dx = uvm.uv_dx.numpy().reshape(uvm.views, -1, 2)
    uv_dy = uvm.uv_dy.numpy().reshape(uvm.views, -1, 2)
    from .threads import in_threads

    def hits(v):  # the texels view v reaches, each once
        sel = np.nonzero(mat[v] == material)[0]
        if len(sel) == 0:
            return np.zeros(0, np.int64)
        _, x, y, _ = footprint_samples(uv[v, sel], uv_dx[v, sel], uv_dy[v, sel], width, height)
        xi = np.floor(x + 0.5).astype(np.int64) % width
        yi = np.floor(y + 0.5).astype(np.int64) % height
        hit = np.zeros(height * width, bool)
        hit[yi * width + xi] = True
        return np.flatnonzero(hit)

    # The views in threads (numpy releases the GIL): a 36 x 1024^2 set took 5 s a view at a time.
    reached = in_threads(hits, uvm.views)
    count = np.bincount(np.concatenate(reached), minlength=height * width) if reached else \
        np.zeros(height * width, np.int64)
    return count.astype(np.int32).reshape(height, width)


def coverage_image(count: np.ndarray, max_count: int | None = None) -> np.ndarray:
    """float32 [Ht, Wt, 3] in [0, 1]: a heatmap of a view count (black = unseen, then dark blue ->
    red -> yellow -> white at `max_count`, default the largest count)."""
    count = np.asarray(count, np.float64)
    top = float(max_count if max_count is not None else max(count.max(), 1.0))
    t = np.clip(count / max(top, 1e-12), 0.0, 1.0)
    stops = np.array([0.0, 1e-6, 0.33, 0.66, 1.0])
    colors = np.array([[0, 0, 0], [0.05, 0.05, 0.45], [0.85, 0.1, 0.1], [1.0, 0.85, 0.1], [1, 1, 1]], np.float64)
    out = np.stack([np.interp(t, stops, colors[:, c]) for c in range(3)], -1)
    out[count <= 0] = 0.0
    return out.astype(np.float32)


__all__ = ["island_mask", "dilate_gutter", "fill_unseen", "texel_coverage", "coverage_image",
           "footprint_samples", "bilinear_taps"]
