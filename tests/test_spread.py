"""Distrust spread in image space (warptex/spread.py, kernels/spread.py; CPU backend)."""
import numpy as np
import pytest
import warp as wp

from warptex.config import OptimizeConfig
from warptex.errors import WarptexError
from warptex.spread import spread_distrust, spread_reference


@pytest.mark.parametrize("window", [3, 5, 9])
def test_spread_kernel_matches_numpy(window):
    """The device spread equals scipy's masked uniform_filter (mode reflect) on covered pixels
    and leaves the others alone; windows up to wider than the image (9 > height 7) reflect."""
    rng = np.random.default_rng(window)
    V, H, W = 2, 7, 11
    s = rng.normal(0.0, 2.0, (V, H, W)).astype(np.float32)
    covered = rng.random((V, H, W)) < 0.7
    material = np.where(covered, 0, -1).astype(np.int32)
    s_dev = wp.array(s.reshape(-1), dtype=float, device="cpu")
    spread_distrust(s_dev, wp.array(material.reshape(-1), dtype=wp.int32, device="cpu"), H, W, window)
    got = s_dev.numpy().reshape(V, H, W)
    want = spread_reference(s, covered, window)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(got[~covered], s[~covered])
    assert (got[covered] >= s[covered]).all() and (got[covered] > s[covered] + 1e-3).any()


def test_spread_window_must_be_odd_and_fit_the_views():
    assert OptimizeConfig(uncertainty_spread=5).uncertainty_spread == 5
    for bad in (-1, 4):
        with pytest.raises(WarptexError, match="uncertainty_spread"):
            OptimizeConfig(uncertainty_spread=bad)
    s = wp.zeros(2 * 6 * 6, dtype=float, device="cpu")
    with pytest.raises(WarptexError, match="wider than the 6 x 6 views"):
        spread_distrust(s, wp.zeros(s.shape[0], dtype=wp.int32, device="cpu"), 6, 6, 13)


def test_the_optimizer_spreads_only_when_asked():
    """The spread changes the run's uncertainty, and with `uncertainty_spread_until` 0 the run is
    bit for bit the run without it; the command line refuses an even window."""
    import argparse

    from warptex.cameras import fibonacci_cameras
    from warptex.cli import _odd_window
    from warptex.config import preset
    from warptex.engine import Renderer
    from warptex.lights import default_light_rig
    from warptex.optimize import optimize
    from warptex.procedural import default_scene
    from warptex.textures import Textures

    renderer = Renderer(default_scene(texture_size=48, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 4, 24, 24)
    truth = Textures.from_scene(renderer.scene)
    targets = renderer.render_numpy(cams, truth)[..., :3].copy()
    targets[0, 6:14, 6:14] = (1.0, 0.0, 1.0)  # one hallucinated patch
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    runs = {}
    for name, over in (("off", {}), ("on", dict(uncertainty_spread=3)),
                       ("never", dict(uncertainty_spread=3, uncertainty_spread_until=0.0))):
        cfg = preset("multiphase", steps=10, maps=("base_color",), untrusted_fill=0.0, **over)
        runs[name] = optimize(renderer, cams, targets, None, cfg, textures=flat)
    assert not np.array_equal(runs["on"].uncertainty, runs["off"].uncertainty)
    np.testing.assert_array_equal(runs["never"].uncertainty, runs["off"].uncertainty)
    assert _odd_window("3") == 3 and _odd_window("0") == 0
    with pytest.raises(argparse.ArgumentTypeError):
        _odd_window("4")
