"""The bundled default asset: a UV-atlased rounded box with a detailed procedural texture set.

Needs no download and is deterministic, so tests, demos and benchmarks can measure texture
recovery quality against a known ground truth.
"""
from __future__ import annotations

import colorsys

import numpy as np

from .errors import WarptexError
from .imageio import srgb_to_linear
from .scene import Material, Scene

# (outward normal, right, up) of each cube face as seen from outside; right x up = normal,
# so grid quads wound (a0,b0) (a1,b0) (a1,b1) are counter-clockwise from outside
_FACES = (
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
)
ATLAS_COLUMNS, ATLAS_ROWS = 3, 2
GUTTER_SRGB = 0.5  # neutral grey outside the UV islands
GUTTER_ROUGHNESS = 0.5

# 3x5 bitmaps of a tiny made-up alphabet: "text-like" marks with sharp, texel-sized edges
_GLYPHS = np.array(
    [
        [0b111, 0b101, 0b101, 0b101, 0b111],
        [0b010, 0b110, 0b010, 0b010, 0b111],
        [0b111, 0b001, 0b111, 0b100, 0b111],
        [0b111, 0b001, 0b011, 0b001, 0b111],
        [0b101, 0b101, 0b111, 0b001, 0b001],
        [0b110, 0b101, 0b110, 0b101, 0b110],
        [0b011, 0b100, 0b100, 0b100, 0b011],
        [0b101, 0b111, 0b111, 0b101, 0b101],
        [0b111, 0b100, 0b110, 0b100, 0b100],
        [0b101, 0b101, 0b010, 0b101, 0b101],
        [0b010, 0b101, 0b111, 0b101, 0b101],
        [0b111, 0b010, 0b010, 0b010, 0b010],
    ],
    np.uint8,
)
_GLYPH_BITS = ((_GLYPHS[:, :, None] >> np.array([2, 1, 0], np.uint8)) & 1).astype(bool)  # [G, 5, 3]


def island_rects(size: int) -> list[tuple[int, int, int]]:
    """Texel rectangle (x0, y0, side) of each face's square UV island in a size x size atlas."""
    cell_w, cell_h = size // ATLAS_COLUMNS, size // ATLAS_ROWS
    gutter = max(2, size // 64)
    side = min(cell_w, cell_h) - 2 * gutter
    rects = []
    for f in range(6):
        col, row = f % ATLAS_COLUMNS, f // ATLAS_COLUMNS
        x0 = col * cell_w + (cell_w - side) // 2
        y0 = row * cell_h + (cell_h - side) // 2
        rects.append((x0, y0, side))
    return rects


def _hsv(h: float, s: float, v: float) -> np.ndarray:
    """sRGB colour [3] from hue (wraps), saturation and value in 0..1."""
    return np.array(colorsys.hsv_to_rgb(float(h) % 1.0, float(s), float(v)))


def _island(side: int, rng: np.random.Generator, face: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sRGB colour [side, side, 3], roughness [side, side], metallic [side, side] of one island."""
    y, x = np.mgrid[0:side, 0:side].astype(np.float32) + 0.5
    hue = face / 6.0 + rng.uniform(-0.03, 0.03)
    # checker in two muted tones of the face's hue
    cells = int(rng.integers(6, 11))
    check = ((np.floor(x / side * cells) + np.floor(y / side * cells)) % 2).astype(np.float32)
    tone_a, tone_b = _hsv(hue, 0.35, 0.85), _hsv(hue + 0.5, 0.25, 0.55)
    color = tone_a * check[..., None] + tone_b * (1 - check[..., None])
    rough = 0.35 + 0.3 * check
    metal = np.zeros((side, side), np.float32)

    # saturated rectangular and round patches
    for _ in range(int(rng.integers(5, 9))):
        w, h = rng.uniform(0.08, 0.3, 2) * side
        cx, cy = rng.uniform(0.1, 0.9, 2) * side
        if rng.random() < 0.5:
            m = (np.abs(x - cx) < w / 2) & (np.abs(y - cy) < h / 2)
        else:
            m = ((x - cx) / (w / 2)) ** 2 + ((y - cy) / (h / 2)) ** 2 < 1
        color[m] = _hsv(rng.random(), rng.uniform(0.6, 1.0), rng.uniform(0.5, 1.0))
        rough[m] = rng.uniform(0.15, 0.9)
    # a few metallic plates (gold / silver / copper tints), smooth
    for _ in range(int(rng.integers(1, 3))):
        w, h = rng.uniform(0.1, 0.22, 2) * side
        cx, cy = rng.uniform(0.15, 0.85, 2) * side
        m = (np.abs(x - cx) < w / 2) & (np.abs(y - cy) < h / 2)
        color[m] = np.array([(1.0, 0.85, 0.5), (0.92, 0.92, 0.95), (0.95, 0.64, 0.54)][int(rng.integers(3))])
        metal[m] = 1.0
        rough[m] = rng.uniform(0.15, 0.35)

    # fine strokes, about one texel wide: anti-aliased distance to random segments
    width = max(0.6, side / 300)
    for _ in range(int(rng.integers(25, 40))):
        p0 = rng.uniform(0.05, 0.95, 2) * side
        p1 = p0 + rng.normal(0, 0.18, 2) * side
        lo = np.clip(np.floor(np.minimum(p0, p1) - 2 * width), 0, side).astype(int)
        hi = np.clip(np.ceil(np.maximum(p0, p1) + 2 * width), 0, side).astype(int)
        if (hi <= lo).any():
            continue
        sx, sy = x[lo[1] : hi[1], lo[0] : hi[0]], y[lo[1] : hi[1], lo[0] : hi[0]]
        d = p1 - p0
        t = np.clip(((sx - p0[0]) * d[0] + (sy - p0[1]) * d[1]) / max(float(d @ d), 1e-6), 0, 1)
        dist = np.hypot(sx - p0[0] - t * d[0], sy - p0[1] - t * d[1])
        cover = np.clip(width + 0.5 - dist, 0, 1)[..., None]
        ink = _hsv(rng.random(), rng.uniform(0, 1), rng.choice([0.08, 0.95]))
        region = color[lo[1] : hi[1], lo[0] : hi[0]]
        region[:] = region * (1 - cover) + ink * cover

    # lines of "text" in dark ink on light labels
    scale = max(1, side // 96)
    gh, gw = 5 * scale, 3 * scale
    for _ in range(int(rng.integers(2, 4))):
        n_chars = int(rng.integers(5, 12))
        lw, lh = n_chars * (gw + scale) + 2 * scale, gh + 2 * scale
        if lw >= side or lh >= side:
            continue
        x0, y0 = int(rng.integers(0, side - lw)), int(rng.integers(0, side - lh))
        color[y0 : y0 + lh, x0 : x0 + lw] = (0.93, 0.92, 0.86)
        rough[y0 : y0 + lh, x0 : x0 + lw] = 0.8
        metal[y0 : y0 + lh, x0 : x0 + lw] = 0.0
        for k, g in enumerate(rng.integers(0, len(_GLYPH_BITS), n_chars)):
            mask = np.kron(_GLYPH_BITS[g], np.ones((scale, scale), bool))
            gx = x0 + scale + k * (gw + scale)
            color[y0 + scale : y0 + scale + gh, gx : gx + gw][mask] = (0.05, 0.05, 0.08)

    # face id as a row of dots in the top-left corner so the island's orientation is visible
    r = max(1.0, side / 40)
    for k in range(face + 1):
        m = (x - (3 * r + k * 3 * r)) ** 2 + (y - 3 * r) ** 2 < r * r
        color[m] = (0.9, 0.1, 0.1)
    # texel-scale grain so that every texel carries signal
    color = color * (1 + rng.normal(0, 0.04, (side, side, 1)))
    rough = rough + rng.normal(0, 0.03, (side, side))
    return np.clip(color, 0, 1), np.clip(rough, 0.05, 1), metal


def procedural_texture(size: int = 256, seed: int = 0) -> dict[str, np.ndarray]:
    """Texture set of the default asset's atlas (see `island_rects`).

    Returns {"base_color": [size, size, 3] float32 linear, "roughness": [size, size] float32,
    "metallic": [size, size] float32}; texels outside the islands hold neutral values.
    """
    if size < 48:
        raise WarptexError(f"procedural texture size must be at least 48, got {size}")
    rng = np.random.default_rng(seed)
    color = np.full((size, size, 3), GUTTER_SRGB, np.float64)
    rough = np.full((size, size), GUTTER_ROUGHNESS, np.float64)
    metal = np.zeros((size, size), np.float64)
    for face, (x0, y0, side) in enumerate(island_rects(size)):
        c, r, m = _island(side, rng, face)
        color[y0 : y0 + side, x0 : x0 + side] = c
        rough[y0 : y0 + side, x0 : x0 + side] = r
        metal[y0 : y0 + side, x0 : x0 + side] = m
    return {
        "base_color": srgb_to_linear(color.astype(np.float32)),
        "roughness": rough.astype(np.float32),
        "metallic": metal.astype(np.float32),
    }


def _arc_param(s: np.ndarray, bevel: float) -> np.ndarray:
    """0..1 arc-length parameter along a face's grid line through the centre (less UV stretch)."""
    p = np.stack([s, np.ones_like(s)], axis=1)
    q = np.clip(p, -(1 - bevel), 1 - bevel)
    d = p - q
    pos = q + bevel * d / np.linalg.norm(d, axis=1, keepdims=True)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    return arc / arc[-1]


def rounded_box(segments: int = 18, bevel: float = 0.25, size: int = 256):
    """Rounded unit box (half-size 1) with one UV island per face.

    Returns positions [N, 3] f32, triangles [T, 3] i32, vertex normals [N, 3] f32,
    vertex uvs [N, 2] f32 (glTF convention, islands from `island_rects(size)`).
    """
    bands = max(2, segments // 4)  # grid lines inside each bevel band: keeps the rounding smooth
    flat = max(1, segments - 2 * bands)
    s = np.concatenate(
        [
            np.linspace(-1, -(1 - bevel), bands + 1),
            np.linspace(-(1 - bevel), 1 - bevel, flat + 1)[1:-1],
            np.linspace(1 - bevel, 1, bands + 1),
        ]
    )
    t = _arc_param(s, bevel)
    k = len(s)
    a, b = np.meshgrid(s, s, indexing="xy")  # a along columns (right), b along rows
    ta, tb = np.meshgrid(t, t, indexing="xy")
    ii, jj = np.meshgrid(np.arange(k - 1), np.arange(k - 1), indexing="xy")
    i00 = (jj * k + ii).reshape(-1)
    quads = np.stack([i00, i00 + 1, i00 + k + 1, i00 + k], axis=1)  # (a0,b0) (a1,b0) (a1,b1) (a0,b1)
    tri_local = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    positions, normals, uvs, triangles = [], [], [], []
    rects = island_rects(size)
    for f, (n, right, up) in enumerate(_FACES):
        n, right, up = (np.asarray(v, np.float64) for v in (n, right, up))
        p = n + a.reshape(-1, 1) * right + b.reshape(-1, 1) * up
        q = np.clip(p, -(1 - bevel), 1 - bevel)
        d = p - q
        nrm = d / np.linalg.norm(d, axis=1, keepdims=True)
        x0, y0, side = rects[f]
        u = (x0 + ta.reshape(-1) * side) / size
        v = (y0 + (1 - tb.reshape(-1)) * side) / size  # b up on the surface = row up in the image
        triangles.append(tri_local + f * k * k)
        positions.append(q + bevel * nrm)
        normals.append(nrm)
        uvs.append(np.stack([u, v], axis=1))
    return (
        np.concatenate(positions).astype(np.float32),
        np.concatenate(triangles).astype(np.int32),
        np.concatenate(normals).astype(np.float32),
        np.concatenate(uvs).astype(np.float32),
    )


def _slab(lo, hi):
    """Axis-aligned box: positions [24, 3], triangles [12, 3], normals [24, 3] (flat, outward)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    positions, normals, triangles = [], [], []
    for f, (n, right, up) in enumerate(_FACES):
        n, right, up = (np.asarray(v, np.float64) for v in (n, right, up))
        corners = np.array([n - right - up, n + right - up, n + right + up, n - right + up])
        positions.append((lo + hi) / 2 + corners * (hi - lo) / 2)
        normals.append(np.repeat(n[None], 4, axis=0))
        triangles.append(np.array([[0, 1, 2], [0, 2, 3]]) + 4 * f)
    return np.concatenate(positions), np.concatenate(triangles), np.concatenate(normals)


def default_scene(texture_size: int = 256, seed: int = 0, stand: bool = True) -> Scene:
    """The bundled asset: a rounded box (~3.9k triangles, 6 UV islands with seams) textured with
    `procedural_texture(texture_size, seed)` (base color, roughness, metallic), standing on an
    untextured slab (a second, factor-only material) unless `stand=False`.
    """
    tex = procedural_texture(texture_size, seed)
    pos, tri, nrm, uv = rounded_box(size=texture_size)
    box = Material(
        name="procedural",
        base_color_factor=np.ones(4, np.float32),
        metallic_factor=1.0,
        roughness_factor=1.0,
        base_color=tex["base_color"],
        roughness=tex["roughness"],
        metallic=tex["metallic"],
    )
    materials = [box]
    positions, triangles = [pos], [tri]
    corner_uv, corner_n = [uv[tri]], [nrm[tri]]
    mids, has_uv = [np.zeros(len(tri), np.int32)], [np.ones(len(tri), bool)]
    if stand:
        materials.append(
            Material(
                name="stand",
                base_color_factor=np.array([0.18, 0.2, 0.23, 1.0], np.float32),
                metallic_factor=0.0,
                roughness_factor=0.7,
            )
        )
        spos, stri, snrm = _slab((-1.5, -1.35, -1.5), (1.5, -1.001, 1.5))
        positions.append(spos)
        triangles.append(stri + len(pos))
        corner_uv.append(np.zeros((len(stri), 3, 2)))
        corner_n.append(snrm[stri])
        mids.append(np.ones(len(stri), np.int32))
        has_uv.append(np.zeros(len(stri), bool))
    return Scene(
        positions=np.concatenate(positions).astype(np.float32),
        triangles=np.concatenate(triangles).astype(np.int32),
        uvs=np.concatenate(corner_uv).astype(np.float32),
        normals=np.concatenate(corner_n).astype(np.float32),
        material_ids=np.concatenate(mids),
        has_uv=np.concatenate(has_uv),
        materials=materials,
        source=None,
        path=None,
    )
