"""Synthetic corruption: seeded, per-view independent, amplitudes and boxes as recorded."""
import json

import numpy as np
import pytest

from warptex.corrupt import (CorruptionConfig, apply_displacement, corrupt_views, draw_boxes,
                             elastic_displacement, random_boxes)
from warptex.errors import WarptexError


def _views(v=4, h=64, w=48, seed=0):
    r = np.random.default_rng(seed)
    images = r.random((v, h, w, 3), dtype=np.float32)
    masks = np.zeros((v, h, w), np.float32)
    masks[:, 16:48, 12:36] = 1.0
    return images, masks


def test_same_seed_same_output_different_seed_different():
    images, masks = _views()
    a = corrupt_views(images, masks, CorruptionConfig(seed=7))
    b = corrupt_views(images, masks, CorruptionConfig(seed=7))
    c = corrupt_views(images, masks, CorruptionConfig(seed=8))
    np.testing.assert_array_equal(a.corrupted, b.corrupted)
    np.testing.assert_array_equal(a.displacements, b.displacements)
    assert a.record == b.record
    assert not np.array_equal(a.corrupted, c.corrupted)
    assert not np.array_equal(a.displacements, c.displacements)


def test_views_independent_of_view_count():
    images, masks = _views(v=4)
    two = corrupt_views(images[:2], masks[:2], CorruptionConfig(seed=3))
    four = corrupt_views(images, masks, CorruptionConfig(seed=3))
    np.testing.assert_array_equal(two.corrupted, four.corrupted[:2])
    np.testing.assert_array_equal(two.masks, four.masks[:2])
    np.testing.assert_array_equal(two.box_masks, four.box_masks[:2])
    assert two.record["views"] == four.record["views"][:2]


def test_boxes_do_not_change_the_displacement():
    images, masks = _views(v=2)
    with_boxes = corrupt_views(images, masks, CorruptionConfig(seed=5))
    without = corrupt_views(images, masks, CorruptionConfig(seed=5, box_count_range=(0, 0)))
    np.testing.assert_array_equal(with_boxes.displacements, without.displacements)
    assert not without.box_masks.any()
    outside = ~with_boxes.box_masks
    np.testing.assert_array_equal(with_boxes.corrupted[outside], without.corrupted[outside])


@pytest.mark.parametrize("h,w", [(64, 64), (40, 96)])
def test_displacement_amplitude_as_configured(h, w):
    u = elastic_displacement(h, w, 2.5, 0.15, np.random.default_rng(0))
    assert u.shape == (h, w, 2) and u.dtype == np.float32
    assert np.sqrt((u.astype(np.float64) ** 2).sum(-1)).max() == pytest.approx(2.5, rel=1e-5)
    # Smooth: neighbouring pixels move almost alike at a correlation length of 0.15 * side.
    assert np.abs(np.diff(u, axis=0)).max() < 0.2 and np.abs(np.diff(u, axis=1)).max() < 0.2

    cfg = CorruptionConfig(elastic_amplitude=0.02, amplitude_jitter=0.0, box_count_range=(0, 0))
    result = corrupt_views(np.zeros((2, h, w, 3), np.float32), None, cfg)
    peak = 0.02 * max(h, w)
    for view in result.record["views"]:
        assert view["amplitude_px"] == pytest.approx(peak)
        assert view["max_displacement_px"] == pytest.approx(peak, rel=1e-5)

    jittered = corrupt_views(np.zeros((6, h, w, 3), np.float32), None,
                             CorruptionConfig(amplitude_px=3.0, amplitude_jitter=0.5))
    drawn = [view["amplitude_px"] for view in jittered.record["views"]]
    assert all(1.5 <= d <= 3.0 for d in drawn) and len(set(drawn)) == 6


def test_constant_displacement_is_integer_shift():
    image = np.random.default_rng(1).random((20, 24, 3), dtype=np.float32)
    u = np.zeros((20, 24, 2), np.float32)
    u[..., 0], u[..., 1] = 3.0, -2.0  # content moves 3 right, 2 up
    out = apply_displacement(image, u)
    # out[y, x] = image[y - dy, x - dx] = image[y + 2, x - 3]
    np.testing.assert_allclose(out[:-2, 3:], image[2:, :-3], atol=1e-6)
    # Edges clamp to the nearest pixel.
    np.testing.assert_allclose(out[:-2, 0], image[2:, 0], atol=1e-6)


def test_half_pixel_displacement_is_bilinear():
    image = np.arange(10, dtype=np.float32)[None, :, None].repeat(4, 0)
    u = np.zeros((4, 10, 2), np.float32)
    u[..., 0] = 0.5
    out = apply_displacement(image, u)
    np.testing.assert_allclose(out[:, 1:, 0], np.tile(np.arange(9) + 0.5, (4, 1)), atol=1e-6)


def test_boxes_drawn_where_recorded():
    images, masks = _views(v=3)
    result = corrupt_views(images, masks, CorruptionConfig(seed=11, box_count_range=(3, 3)))
    for v, view in enumerate(result.record["views"]):
        assert len(view["boxes"]) == 3
        expected = np.zeros(images.shape[1:3], bool)
        for box in view["boxes"]:
            assert 0 <= box["x0"] < box["x1"] <= images.shape[2]
            assert 0 <= box["y0"] < box["y1"] <= images.shape[1]
            expected[box["y0"]:box["y1"], box["x0"]:box["x1"]] = True
        np.testing.assert_array_equal(result.box_masks[v], expected)
        # The last-drawn box is fully visible with its recorded colour.
        last = view["boxes"][-1]
        patch = result.corrupted[v, last["y0"]:last["y1"], last["x0"]:last["x1"]]
        np.testing.assert_allclose(patch, np.broadcast_to(np.float32(last["color"]), patch.shape))
    json.dumps(result.record)  # every parameter is JSON-serialisable


def test_box_centres_on_object_and_mask_kept():
    mask = np.zeros((80, 80), np.float32)
    mask[50:60, 10:20] = 1.0
    rng = np.random.default_rng(2)
    boxes = random_boxes(80, 80, (20, 20), (0.05, 0.1), rng, mask)
    for b in boxes:
        cx, cy = (b["x0"] + b["x1"]) / 2, (b["y0"] + b["y1"]) / 2
        assert 49 <= cy <= 61 and 9 <= cx <= 21
    images = np.ones((1, 80, 80, 4), np.float32)
    painted, box_mask = draw_boxes(images[0], boxes)
    np.testing.assert_array_equal(painted[..., 3], 1.0)  # coverage channel untouched
    assert box_mask.any()

    result = corrupt_views(images, mask[None], CorruptionConfig(amplitude_px=0.0))
    np.testing.assert_array_equal(result.masks, mask[None])  # boxes keep the mask


def test_mask_warped_with_the_image():
    images = np.zeros((1, 64, 64, 3), np.float32)
    images[0, 20:40, 20:40] = 1.0
    result = corrupt_views(images, images[..., 0], CorruptionConfig(amplitude_px=3.0,
                                                                   box_count_range=(0, 0)))
    np.testing.assert_allclose(result.masks[0], result.corrupted[0, ..., 0], atol=1e-6)
    assert not np.array_equal(result.masks[0], images[0, ..., 0])


def test_bad_shapes_raise():
    with pytest.raises(WarptexError):
        corrupt_views(np.zeros((8, 8, 3), np.float32))
    with pytest.raises(WarptexError):
        corrupt_views(np.zeros((1, 8, 8, 3), np.float32), np.zeros((1, 8, 9), np.float32))
