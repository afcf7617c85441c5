"""The targets' shared matte erosion (warptex/matte.py) and the kernel that moves a matte's edge
(kernels/matte.py), held to its numpy reference on the CPU."""
import numpy as np
import pytest
import warp as wp

from warptex.matte import moved_mattes, outline_erosions, shared_erosion
from warptex.kernels import matte as K
from warptex.reference.matte import cut_rgba, move_mask_edge


def _discs(V, H, W, radius, centres):
    ys, xs = np.mgrid[0:H, 0:W] + 0.5
    return np.stack([(np.hypot(xs - cx, ys - cy) <= radius).astype(np.float32) for cx, cy in centres[:V]])


@pytest.mark.parametrize("grow", [-1.3, 0.0, 0.7, 2.2])
def test_move_mask_edge_matches_reference(device, grow):
    V, H, W = 2, 24, 31
    masks = _discs(V, H, W, 7.5, [(12.0, 11.0), (25.0, 20.0)])  # the second is cut by the frame
    masks[1, 2:5, 3:9] = 0.8  # a separate blob, and values that are not 0 or 1
    masks[0, 10, 12] = 0.0  # a one-pixel hole
    flat = wp.array(masks.reshape(-1), dtype=float, device=device)
    out = moved_mattes(flat, grow, H, W, device).numpy().reshape(V, H, W)
    radius = int(np.ceil(abs(grow))) + 2
    np.testing.assert_allclose(out, move_mask_edge(masks, grow, radius), atol=1e-6)
    if grow == 0.0:  # the edge stays: the matte is its own threshold
        np.testing.assert_array_equal(out, (masks > 0.5).astype(np.float32))
    else:  # the area grows (shrinks) by about the perimeter times the move
        inside = masks[0] > 0.5
        perimeter = 2 * np.pi * 7.5
        assert abs((out[0].sum() - inside.sum()) / perimeter - grow) < 0.35 * max(abs(grow), 1.0)


def test_outline_erosions_tell_an_eroded_matte_from_a_shift():
    V, H, W = 3, 64, 64
    coverage = _discs(V, H, W, 16.0, [(30.0, 33.0), (34.0, 30.0), (32.0, 32.0)])
    eroded = move_mask_edge(coverage, -1.0, 4)
    np.testing.assert_allclose(outline_erosions(coverage, eroded), -1.0, atol=0.15)
    dilated = move_mask_edge(coverage, 1.5, 4)
    np.testing.assert_allclose(outline_erosions(coverage, dilated), 1.5, atol=0.2)
    shifted = _discs(V, H, W, 16.0, [(32.0, 33.0), (34.0, 28.5), (33.0, 31.0)])  # shifts of 1-2 px
    np.testing.assert_allclose(outline_erosions(coverage, shifted), 0.0, atol=0.15)
    np.testing.assert_array_equal(outline_erosions(coverage, coverage), 0.0)


def test_shared_erosion_is_the_views_common_one():
    assert shared_erosion(np.full(12, -0.9) + np.linspace(-0.03, 0.03, 12)) == pytest.approx(-0.9, abs=0.01)
    # An elastic warp's per-view erosions: either sign, spread wider than their median.
    assert shared_erosion(np.array([0.72, 0.17, -0.53, -0.06, -0.5, -0.59, -0.52, -0.71, 0.19, 0.22, -0.19, 0.13])) == 0.0
    # A round outline zoomed in on some views and out on others: two clusters, no shared erosion.
    assert shared_erosion(np.array([-1.89, -1.87, -1.9, -1.89, 1.92, 1.94, 1.9, 1.92, -1.89, 1.93, 1.92, 1.92])) == 0.0
    assert shared_erosion(np.full(6, 0.03)) == 0.0  # below MATTE_MIN_PX
    assert shared_erosion(np.full(6, 5.0)) == 0.0  # beyond MATTE_MAX_PX: not a matte's edge
    assert shared_erosion(np.array([])) == 0.0


def test_cut_rgba_matches_reference(rng, device):
    image, matte = rng.random((2, 5, 7, 4)).astype(np.float32), rng.random((2, 5, 7)).astype(np.float32)
    out = wp.empty(70, dtype=wp.vec4, device=device)
    wp.launch(K.cut_rgba, dim=70, device=device, inputs=[wp.array(image.reshape(-1, 4), dtype=wp.vec4, device=device),
                                                         wp.array(matte.reshape(-1), dtype=float, device=device)],
              outputs=[out])
    np.testing.assert_allclose(out.numpy().reshape(2, 5, 7, 4), cut_rgba(image, matte), rtol=1e-6)
