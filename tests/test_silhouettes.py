"""The silhouettes' summaries on the device (kernels/silhouette.py) against the host reference
(Silhouettes.of_arrays, reframe.node_weights)."""
import numpy as np
import pytest
import warp as wp

from warptex.reframe import node_weights
from warptex.silhouettes import Silhouettes, device_node_weights, shrink_factor


@pytest.mark.parametrize("height,width", [(40, 56), (300, 530)])
def test_device_summaries_are_the_host_ones(device, rng, height, width):
    """Mass, first moment, background share, mismatch against a matte and the shrunk views: the
    kernels' float64 row sums and box means against numpy's, on a view size that is shrunk (by
    3, with rows and columns left over) and on one that is not."""
    V = 2
    coverage = (rng.random((V, height, width)) > 0.6).astype(np.float32)
    coverage[0, :5] = rng.random((5, width)).astype(np.float32)  # fractional coverage too
    mattes = np.clip(coverage + rng.normal(0, 0.3, coverage.shape), 0, 1).astype(np.float32)
    host = Silhouettes.of_arrays(coverage, mattes)
    flat = lambda a: wp.array(a.reshape(-1), dtype=float, device=device)  # noqa: E731
    got = Silhouettes.of_device(flat(coverage), V, height, width, flat(mattes))
    assert got.factor == host.factor == shrink_factor(height, width) and (got.height, got.width) == (height, width)
    assert got.shrunk.shape == host.shrunk.shape == (V, height // got.factor, width // got.factor)
    np.testing.assert_allclose(got.shrunk, host.shrunk, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got.mass, host.mass, rtol=1e-12)
    np.testing.assert_allclose(got.moment, host.moment, rtol=1e-12)
    np.testing.assert_allclose(got.mismatch, host.mismatch, rtol=1e-12)
    np.testing.assert_array_equal(got.background, host.background)
    assert (host.mismatch > 0).all() and (0 < host.background).all() and (host.background < 1).all()
    alone = Silhouettes.of_device(flat(coverage), V, height, width)
    assert alone.mismatch is None and Silhouettes.of_arrays(coverage).mismatch is None
    np.testing.assert_array_equal(alone.moment, got.moment)


def test_device_node_weights_are_the_host_ones(device, rng):
    """The coverage each grid node gathers, by the kernel's column sums, is reframe.node_weights'."""
    V, H, W, g = 2, 37, 45, 6
    coverage = (rng.random((V, H, W)) > 0.5).astype(np.float32)
    got = device_node_weights(wp.array(coverage.reshape(-1), dtype=float, device=device), V, H, W, g)
    np.testing.assert_allclose(got, node_weights(coverage, g), rtol=1e-12)
