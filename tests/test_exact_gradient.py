"""The exact-gradient reference (warptex/reference/exact_gradient.py), the yardstick of the
finite-difference noise floor: its sampler reproduces the engine's unlit frames, its transpose is
the sampler's adjoint, and its fit converges on clean targets."""
import numpy as np

from warptex.cameras import fibonacci_cameras
from warptex.engine import Renderer
from warptex.procedural import default_scene
from warptex.reference.exact_gradient import LinearSampler, exact_fit
from warptex.textures import Textures


def _setup():
    scene = default_scene(texture_size=64, stand=False)
    r = Renderer(scene, shader="unlit", device="cpu")
    center, radius = scene.bounding_sphere()
    cams = fibonacci_cameras(center, radius, 3, 40, 40)
    return r, cams, Textures.from_scene(scene)


def test_sampler_matches_engine_and_transpose_is_adjoint():
    r, cams, true = _setup()
    uvm = r.uv_map(cams)
    lay = true.layouts["base_color"]
    s = LinearSampler(uvm.material.numpy(), uvm.uv.numpy(), uvm.uv_dx.numpy(), uvm.uv_dy.numpy(), 0,
                      lay.widths[0], lay.heights[0])
    img = true.image("base_color", 0)
    frame = r.render_numpy(cams, true)[..., :3].reshape(-1, 3)[s.pixels]
    np.testing.assert_allclose(s.sample(img), frame, atol=2e-4)
    rng = np.random.default_rng(0)
    x = rng.normal(size=img.shape)
    y = rng.normal(size=(len(s.pixels), 3))
    assert abs((s.sample(x) * y).sum() - (x * s.transpose(y, 3)).sum()) < 1e-8 * np.abs(x).sum() * np.abs(y).sum()


def test_exact_fit_converges():
    r, cams, true = _setup()
    clean = r.render_numpy(cams, true)
    start = true.copy()
    start.data["base_color"] = np.full_like(true["base_color"], 0.5)
    fitted = exact_fit(r, cams, clean[..., :3], clean[..., 3], start, steps=60, lr=0.05, lr_decay=0.1)
    err = lambda t: float(((r.render_numpy(cams, t)[..., :3] - clean[..., :3]) ** 2).mean())  # noqa: E731
    assert err(fitted) < 0.05 * err(start)
