"""kernels/elementwise.py against numpy (CPU backend)."""
import numpy as np
import warp as wp

from warptex.kernels import elementwise


def test_multiply(device, rng):
    a, b = rng.random(37, dtype=np.float32), rng.random(37, dtype=np.float32)
    out = wp.zeros(37, dtype=float, device=device)
    wp.launch(elementwise.multiply, dim=37, inputs=[wp.array(a, device=device), wp.array(b, device=device)],
              outputs=[out], device=device)
    np.testing.assert_allclose(out.numpy(), a * b, rtol=1e-6)


def test_uv_map_material_and_alpha(device, rng):
    P, T = 50, 6
    tri = rng.integers(-1, T, P).astype(np.int32)
    mat = np.where(tri >= 0, rng.integers(0, 3, P), -1).astype(np.int32)
    has_uv = rng.integers(0, 2, T).astype(np.int32)
    out_m = wp.zeros(P, dtype=wp.int32, device=device)
    out_c = wp.zeros(P, dtype=float, device=device)
    wp.launch(elementwise.uv_map_material, dim=P, device=device,
              inputs=[wp.array(mat, device=device), wp.array(tri, device=device), wp.array(has_uv, device=device)],
              outputs=[out_m, out_c])
    expect = np.where((tri >= 0) & (has_uv[np.maximum(tri, 0)] != 0), mat, -1)
    np.testing.assert_array_equal(out_m.numpy(), expect)
    np.testing.assert_array_equal(out_c.numpy(), (mat >= 0).astype(np.float32))
    img = rng.random((P, 4), dtype=np.float32)
    alpha = wp.zeros(P, dtype=float, device=device)
    wp.launch(elementwise.alpha_channel, dim=P, inputs=[wp.array(img, dtype=wp.vec4, device=device)],
              outputs=[alpha], device=device)
    np.testing.assert_array_equal(alpha.numpy(), img[:, 3])


def test_clamp_rgb_and_ldr_engine(device, rng):
    img = (rng.random((40, 4), dtype=np.float32) * 4 - 1).astype(np.float32)
    a = wp.array(img, dtype=wp.vec4, device=device)
    wp.launch(elementwise.clamp_rgb, dim=40, inputs=[a], device=device)
    expect = img.copy()
    expect[:, :3] = np.clip(expect[:, :3], 0, 1)
    np.testing.assert_array_equal(a.numpy(), expect)

    from warptex.cameras import fibonacci_cameras
    from warptex.engine import Renderer
    from warptex.procedural import default_scene

    scene = default_scene(texture_size=48, stand=False)
    c, r = scene.bounding_sphere()
    cams = fibonacci_cameras(c, r, 3, 48, 48)
    from warptex.lights import LightRig

    rig = LightRig(directions=[(0.0, 1.0, 0.5)], colors=[(6.0, 6.0, 6.0)], ambient=(0.1, 0.1, 0.1))
    hdr = Renderer(scene, lights=rig, device=device).render(cams).numpy()
    ldr = Renderer(scene, lights=rig, device=device, ldr=True).render(cams).numpy()
    assert hdr[..., :3].max() > 1.0
    np.testing.assert_allclose(ldr[..., :3], np.clip(hdr[..., :3], 0, 1), atol=1e-6)


def test_fill_per_view(device):
    values = np.float32([0.5, -2.0, 3.0])
    out = wp.zeros(3 * 7, dtype=float, device=device)
    wp.launch(elementwise.fill_per_view, dim=21, device=device, inputs=[wp.array(values, device=device), 7],
              outputs=[out])
    np.testing.assert_array_equal(out.numpy(), np.repeat(values, 7))


def test_check_finite_counts_and_clamps(device):
    a = np.float32([0.5, np.nan, 2.0, -1.0, np.inf, -np.inf, 0.25])
    arr = wp.array(a, device=device)
    bad = wp.zeros(2, dtype=wp.int32, device=device)
    wp.launch(elementwise.check_finite, dim=len(a), device=device, inputs=[arr, 0.0, 1.0, 1, bad])
    assert bad.numpy().tolist() == [0, 3]
    got = arr.numpy()
    ok = np.isfinite(a)
    np.testing.assert_array_equal(got[ok], np.clip(a[ok], 0, 1))
    # lo > hi: count only, values untouched.
    b = wp.array(np.float32([3.0, -4.0]), device=device)
    wp.launch(elementwise.check_finite, dim=2, device=device, inputs=[b, 1.0, -1.0, 0, bad])
    assert bad.numpy().tolist() == [0, 3]
    np.testing.assert_array_equal(b.numpy(), [3.0, -4.0])


def test_split_rgba(device):
    a = np.random.default_rng(3).random((11, 4)).astype(np.float32)
    rgb = wp.zeros(11, dtype=wp.vec3, device=device)
    alpha = wp.zeros(11, dtype=float, device=device)
    wp.launch(elementwise.split_rgba, dim=11, device=device, inputs=[wp.array(a, dtype=wp.vec4, device=device)],
              outputs=[rgb, alpha])
    np.testing.assert_array_equal(rgb.numpy(), a[:, :3])
    np.testing.assert_array_equal(alpha.numpy(), a[:, 3])
