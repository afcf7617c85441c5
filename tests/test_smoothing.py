"""kernels/smoothing.py (the texture gradient's blur over the seen texels) against its numpy
twin in warptex/reference/gradient.py, and the estimator's use of it (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.estimator import FiniteDifferenceEstimator
from warptex.reference.gradient import blur_gradient_masked
from warptex.textures import make_layout


class _NoUV:  # smooth_gradient reads only the map tables and W_t
    pass


@pytest.mark.parametrize("name, channels", [("base_color", 3), ("roughness", 1)])
def test_blur_over_seen_texels_is_the_numpy_normalized_convolution(name, channels):
    rng = np.random.default_rng(0)
    sizes = [(12, 16), (7, 5)]  # two materials, one of odd size (wrap addressing on both axes)
    layout = make_layout(name, sizes)
    est = FiniteDifferenceEstimator(_NoUV(), {name: layout}, 1, "cpu")
    t = est.maps[name]
    grad = np.zeros(layout.size, np.float32)
    weight = np.zeros(layout.size // channels, np.float32)
    pieces = []
    for m, (h, w) in enumerate(sizes):
        g = rng.normal(size=(h, w, channels)).astype(np.float32)
        seen = rng.random((h, w)) > 0.35
        wt = np.where(seen, rng.uniform(0.01, 2.0, (h, w)), 0.0).astype(np.float32)
        o = int(layout.offsets[m])
        grad[o:o + h * w * channels] = g.reshape(-1)
        weight[o // channels:o // channels + h * w] = wt.reshape(-1)
        pieces.append((o, h, w, g, seen))
    t.grad_weight.assign(weight)
    for sigma in (0.7, 2.5):
        out = est.smooth_gradient(name, wp.array(grad, dtype=float, device="cpu"), sigma).numpy()
        radius = max(1, int(np.ceil(3.0 * sigma)))
        for o, h, w, g, seen in pieces:
            expected = blur_gradient_masked(g, seen, sigma, radius)
            got = out[o:o + h * w * channels].reshape(h, w, channels)
            np.testing.assert_allclose(got, expected, rtol=2e-5, atol=2e-6)
            assert (got[~seen] == 0).all()  # a texel no view sees gets no step
        # A constant gradient over the seen texels stays that constant: the normalization.
        const = np.where(np.repeat(weight > 0, channels), 0.25, -7.0).astype(np.float32)
        flat = est.smooth_gradient(name, wp.array(const, dtype=float, device="cpu"), sigma).numpy()
        np.testing.assert_allclose(flat[np.repeat(weight > 0, channels)], 0.25, rtol=1e-5)
