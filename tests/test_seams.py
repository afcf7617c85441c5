"""warptex.seams: island masks, gutter dilation, unseen fill and per-texel view coverage (CPU)."""
import numpy as np
import pytest

from warptex.cameras import fibonacci_cameras, orbit_cameras
from warptex.engine import Renderer
from warptex.procedural import default_scene, island_rects
from warptex.seams import coverage_image, dilate_gutter, fill_unseen, island_mask, texel_coverage

SIZE = 64


@pytest.fixture(scope="module")
def scene():
    return default_scene(texture_size=SIZE, stand=False)


def rect_mask(size):
    mask = np.zeros((size, size), bool)
    for x0, y0, side in island_rects(size):
        mask[y0 : y0 + side, x0 : x0 + side] = True
    return mask


def test_island_mask_matches_rects(scene):
    rects = rect_mask(SIZE)
    exact = island_mask(scene, 0, SIZE, SIZE, margin=0.0)
    np.testing.assert_array_equal(exact, rects)
    conservative = island_mask(scene, 0, SIZE, SIZE)  # 1-texel margin
    assert conservative[rects].all()
    ring = np.zeros_like(rects)
    for x0, y0, side in island_rects(SIZE):
        ring[y0 - 1 : y0 + side + 1, x0 - 1 : x0 + side + 1] = True
    np.testing.assert_array_equal(conservative, ring)  # the islands plus one ring, no more
    assert (~conservative).sum() > 0.4 * SIZE * SIZE  # the gutter stays out


def test_island_mask_single_triangle_brute_force():
    class Tri:
        uvs = np.array([[[0.1, 0.2], [0.8, 0.35], [0.3, 0.9]]], np.float32)
        material_ids = np.zeros(1, np.int32)
        has_uv = np.ones(1, bool)

    h, w = 40, 50
    mask = island_mask(Tri, 0, h, w, margin=0.0)
    y, x = np.mgrid[0:h, 0:w]
    p = np.stack([(x + 0.5) / w, (y + 0.5) / h], -1)
    a, b, c = Tri.uvs[0].astype(np.float64)

    def side(p0, p1):
        return (p1[0] - p0[0]) * (p[..., 1] - p0[1]) - (p1[1] - p0[1]) * (p[..., 0] - p0[0])

    s = np.stack([side(a, b), side(b, c), side(c, a)])
    inside = (s >= -1e-9).all(0) | (s <= 1e-9).all(0)
    np.testing.assert_array_equal(mask, inside)
    assert not island_mask(Tri, 1, h, w).any()  # another material


def test_dilate_gutter(scene, rng):
    valid = island_mask(scene, 0, SIZE, SIZE, margin=0.0)
    image = rng.uniform(0.2, 0.7, (SIZE, SIZE, 3)).astype(np.float32)
    image[~valid] = np.nan  # background must never leak through
    for rings in (0, 4):
        out = dilate_gutter(image, valid, rings=rings)
        np.testing.assert_array_equal(out[valid], image[valid])
        assert np.isfinite(out).all()
        lo, hi = image[valid].min(0), image[valid].max(0)
        assert (out >= lo - 1e-6).all() and (out <= hi + 1e-6).all()
    # 1-channel image and a constant island: every gutter texel takes the island value
    mono = np.where(valid, 0.3, 5.0).astype(np.float32)
    np.testing.assert_allclose(dilate_gutter(mono, valid), 0.3, atol=1e-6)


def test_fill_unseen_smooth(rng):
    h, w = 48, 40
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = np.stack([x / w, y / h, 0.5 + 0 * x], -1)
    seen = rng.random((h, w)) < 0.3
    seen[10:30, 5:25] = False  # a large hole
    out = fill_unseen(np.where(seen[..., None], ramp, -7.0), seen)
    np.testing.assert_array_equal(out[seen], ramp[seen])
    lo, hi = ramp[seen].min(0), ramp[seen].max(0)
    assert (out >= lo - 1e-6).all() and (out <= hi + 1e-6).all()
    # smooth: a ramp is filled close to itself, with no jumps between neighbours
    assert np.abs(out - ramp)[~seen].mean() < 0.03
    assert np.abs(np.diff(out[..., 0], axis=1)).max() < 0.15
    mono = fill_unseen(np.where(seen, 0.25, 9.0), seen)
    np.testing.assert_allclose(mono, 0.25, atol=1e-6)


def test_texel_coverage_counts_views(scene, device):
    engine = Renderer(scene, shader="lambert", device=device)
    layout = engine.textures.layouts["base_color"]
    center, radius = scene.bounding_sphere()
    # four side views, each seeing one face head-on: (+z, +x, -z, -x) = islands 4, 0, 5, 1
    sides = orbit_cameras(center, radius, elevations_deg=(0.0,), azimuths=[0.0, 90.0, 180.0, 270.0],
                          width=96, height=96)
    count = texel_coverage(engine, sides, layout, 0)
    assert count.shape == (SIZE, SIZE) and count.dtype == np.int32
    rects = island_rects(SIZE)
    for face, expected in ((0, 1), (1, 1), (4, 1), (5, 1), (2, 0), (3, 0)):
        x0, y0, side = rects[face]
        inner = count[y0 + side // 3 : y0 + 2 * side // 3, x0 + side // 3 : x0 + 2 * side // 3]
        assert (inner == expected).all(), (face, np.unique(inner))
    # the same views repeated k times count k times
    cams = fibonacci_cameras(center, radius, 5, 64, 64)
    single = texel_coverage(engine, cams, layout, 0)
    triple = texel_coverage(engine, cams[np.array([0, 1, 2, 3, 4] * 3)], layout, 0)
    np.testing.assert_array_equal(triple, 3 * single)
    assert single.max() <= 5 and single[rect_mask(SIZE)].mean() > 1.0
    heat = coverage_image(single)
    assert heat.shape == (SIZE, SIZE, 3) and heat.min() >= 0 and heat.max() <= 1
    assert (heat[single == 0] == 0).all() and (heat[single > 0].sum(-1) > 0).all()
