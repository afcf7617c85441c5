"""The alignment pyramid's blur (kernels/pyramid.py) held to its numpy reference, and what it is
for: the coarse levels pull a view toward the target's outline where the sharp images cannot."""
import numpy as np
import warp as wp

from warptex.deformation import DeformationGrids, gaussian_taps
from warptex.kernels import pyramid as K
from warptex.reference import deformation as R


def _arr(a, dtype, device):
    shape = (-1,) if dtype is float else (-1, dtype._length_)
    return wp.array(np.ascontiguousarray(a, np.float32).reshape(shape), dtype=dtype, device=device)


def test_gaussian_taps():
    taps = gaussian_taps(1.5)
    assert len(taps) == 2 * 5 + 1 and abs(taps.sum() - 1) < 1e-6
    assert np.allclose(taps, taps[::-1]) and taps.argmax() == 5


def test_blur_matches_reference(rng, device):
    V, H, W = 2, 9, 13
    taps = gaussian_taps(1.2)
    r = (len(taps) - 1) // 2
    image = rng.random((V, H, W, 4))
    image[..., 3] = 0.0
    image[0, :2, :3, 3] = 1.0  # one small patch: the blurred support ends within the image
    target, mask = rng.random((V, H, W, 3)), rng.random((V, H, W))
    P, t = V * H * W, _arr(taps, float, device)
    rgb, alpha = wp.empty(P, dtype=wp.vec3, device=device), wp.empty(P, dtype=float, device=device)
    out4 = wp.empty(P, dtype=wp.vec4, device=device)
    wp.launch(K.blur_axis_rgba_split, dim=P, device=device, inputs=[_arr(image, wp.vec4, device), t, r, H, W, 0],
              outputs=[rgb, alpha])
    half = R.blur_views(image, taps, axes=(2,))  # the first pass alone, along x
    assert np.allclose(rgb.numpy().reshape(V, H, W, 3), half[..., :3], atol=1e-5)
    assert np.allclose(alpha.numpy().reshape(V, H, W), half[..., 3], atol=1e-5)
    wp.launch(K.blur_axis_rgba_join, dim=P, device=device, inputs=[rgb, alpha, t, r, H, W, 1, 0.05], outputs=[out4])
    ref = R.blur_views(image, taps, support=0.05)
    assert np.allclose(out4.numpy().reshape(V, H, W, 4), ref, atol=1e-5)
    assert 0 < ref[..., 3].mean() < 1  # the support step is exercised both ways
    scratch3, out3 = (wp.empty(P, dtype=wp.vec3, device=device) for _ in range(2))
    m = _arr(mask, float, device)
    wp.launch(K.blur_axis_rgb, dim=P, device=device, inputs=[_arr(target, wp.vec3, device), m, 1, t, r, H, W, 0],
              outputs=[scratch3])
    wp.launch(K.blur_axis_rgb, dim=P, device=device, inputs=[scratch3, m, 0, t, r, H, W, 1], outputs=[out3])
    assert np.allclose(out3.numpy().reshape(V, H, W, 3), R.blur_views(target, taps, mask=mask), atol=1e-5)


def _disc(H, W, cx, cy, radius):
    ys, xs = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    return (((xs - cx) ** 2 + (ys - cy) ** 2) < radius ** 2).astype(np.float64)


def test_coarse_levels_align_on_the_outline(device):
    """A uniformly coloured disc, its target 3 px right and 2 px up: inside, a shift changes
    nothing, so only the outline tells. Blurred (a coarse level), the grids recover the shift;
    sharp, they cannot (the mask's confidence fades the outline's pixels out)."""
    V, H, W, g = 1, 40, 40, 2
    shift = np.array([3.0, -2.0])
    cover = _disc(H, W, 20, 20, 11)
    image = np.concatenate([0.6 * cover[..., None] * np.ones(3), cover[..., None]], -1)[None]
    alpha = _disc(H, W, 20 + shift[0], 20 + shift[1], 11)
    target = np.concatenate([0.6 * alpha[..., None] * np.ones(3), alpha[..., None]], -1)[None]
    image_wp = _arr(image, wp.vec4, device)
    s = wp.zeros(V * H * W, dtype=float, device=device)

    def recovered(blur):
        grids = DeformationGrids(target.astype(np.float32), None, g, device)
        for _ in range(25):
            grids.gauss_newton_step(image_wp, s, wp.vec3(1.0, 1.0, 1.0), 0, 0, 1e-6, 2.0, 0.5, 0.1, 0.2, 2.0,
                                    gain=True, blur_sigma=blur)
        return grids.offsets_numpy()[0].reshape(-1, 2).mean(0)

    assert np.abs(recovered(2.0) - shift).max() < 0.5, recovered(2.0)
    assert np.abs(recovered(0.0)).max() < 0.5 * np.abs(shift).max(), recovered(0.0)
