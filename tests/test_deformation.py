"""Deformation-grid kernels held to the numpy reference (warptex/reference/deformation.py)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels import deformation as K
from warptex.reference import colour as RC
from warptex.reference import deformation as R

SIZES = [(2, 24, 40, 4), (2, 33, 20, 8)]  # (views, height, width, grid)
YCOCG_W = (0.1, 1.0, 1.0)


def _arr(a, dtype, device):
    shape = (-1,) if dtype is float else (-1, dtype._length_)
    return wp.array(np.ascontiguousarray(a, np.float32).reshape(shape), dtype=dtype, device=device)


def _launch_warp(tgt, mask, grids, device, coverage=None, colour=None, flags=False):
    V, H, W, _ = tgt.shape
    g = grids.shape[1]
    out_rgb = wp.zeros(V * H * W, dtype=wp.vec3, device=device)
    out_mask = wp.zeros(V * H * W, dtype=float, device=device)
    clipped = wp.zeros(V * H * W, dtype=wp.uint8, device=device)
    coverage = np.ones((V, H, W)) if coverage is None else coverage
    maps = np.zeros((V, 3, 4)) if colour is None else colour
    wp.launch(K.warp_targets, dim=V * H * W, device=device,
              inputs=[_arr(tgt, wp.vec3, device), _arr(mask, float, device), _arr(grids, wp.vec2, device), g, H, W,
                      _arr(coverage, float, device), _arr(maps, float, device), int(colour is not None), 1.0 - 1e-4],
              outputs=[out_rgb, out_mask, clipped])
    if flags:
        return out_rgb.numpy().reshape(V, H, W, 3), out_mask.numpy().reshape(V, H, W), clipped.numpy()
    return out_rgb.numpy().reshape(V, H, W, 3), out_mask.numpy().reshape(V, H, W)


def _launch_pixel_gradient(image, tgt, mask, s, grids, weights, ycocg, use_unc, eps_stab, delta, device):
    V, H, W, _ = image.shape
    g = grids.shape[1]
    out = wp.zeros(V * H * W, dtype=wp.vec2, device=device)
    wp.launch(K.grid_pixel_gradient, dim=V * H * W, device=device,
              inputs=[_arr(image, wp.vec4, device), _arr(tgt, wp.vec3, device), _arr(mask, float, device),
                      _arr(s, float, device), _arr(grids, wp.vec2, device), g, H, W, wp.vec3(*weights),
                      ycocg, use_unc, eps_stab, delta],
              outputs=[out])
    return out.numpy().reshape(V, H, W, 2)


def _launch_downsample(pixel_grad, g, mean, device):
    V, H, W, _ = pixel_grad.shape
    grad = wp.zeros(V * g * g, dtype=wp.vec2, device=device)
    weight = wp.zeros(V * g * g, dtype=float, device=device)
    wp.launch(K.grid_downsample, dim=V * g * g, device=device,
              inputs=[_arr(pixel_grad, wp.vec2, device), g, H, W, int(mean)], outputs=[grad, weight])
    return grad.numpy().reshape(V, g, g, 2), weight.numpy().reshape(V, g, g)


def _launch_smoothness(grids, lam, initial_grad, device):
    V, g = grids.shape[:2]
    grad = _arr(initial_grad, wp.vec2, device)
    loss = wp.zeros(V, dtype=float, device=device)
    wp.launch(K.laplacian_smoothness, dim=V * g * g, device=device,
              inputs=[_arr(grids, wp.vec2, device), g, lam, 1, grad, loss])
    return grad.numpy().reshape(V, g, g, 2), loss.numpy()


def _random_case(rng, V, H, W, g):
    tgt = rng.random((V, H, W, 3))
    mask = (rng.random((V, H, W)) > 0.2).astype(np.float64)
    grids = rng.normal(0.0, 2.0, (V, g, g, 2))
    image = rng.random((V, H, W, 4))
    image[..., 3] = np.where(rng.random((V, H, W)) > 0.3, image[..., 3], 0.0)
    s = rng.uniform(-1.0, 1.0, (V, H, W))
    return tgt, mask, grids, image, s


@pytest.mark.parametrize("V,H,W,g", SIZES)
def test_upsample_matches_reference_and_hits_nodes(V, H, W, g, rng, device):
    """upsample_grid, read back through warp_targets of a target that encodes pixel coordinates."""
    grids = rng.normal(0.0, 1.5, (V, g, g, 2))
    dense = R.upsample_grid_dense(grids, H, W)
    # align corners: the corner pixels carry the corner nodes exactly
    np.testing.assert_allclose(dense[:, 0, 0], grids[:, 0, 0])
    np.testing.assert_allclose(dense[:, -1, -1], grids[:, -1, -1])
    # a linear-in-x target with room to spare (no clamping) turns the sampled value into x + dx
    xs, ys = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    small = 0.25 * grids / np.abs(grids).max()
    tgt = np.stack([xs, ys, 0.0 * xs], -1)[None].repeat(V, 0)
    got, _ = _launch_warp(tgt, np.ones((V, H, W)), small, device)
    off = R.upsample_grid_dense(small, H, W)
    inside = (xs > 1) & (xs < W - 2) & (ys > 1) & (ys < H - 2)
    np.testing.assert_allclose(got[:, inside, 0], (xs + off[..., 0])[:, inside], atol=1e-4)
    np.testing.assert_allclose(got[:, inside, 1], (ys + off[..., 1])[:, inside], atol=1e-4)


@pytest.mark.parametrize("V,H,W,g", SIZES + [(2, 9, 11, 1)])
def test_warp_targets_matches_reference(V, H, W, g, rng, device):
    tgt, mask, grids, _, _ = _random_case(rng, V, H, W, g)
    rgb, m = _launch_warp(tgt, mask, grids, device)
    ref_rgb, ref_m = R.warp_targets(tgt, mask, grids)
    np.testing.assert_allclose(rgb, ref_rgb, atol=1e-5)
    np.testing.assert_allclose(m, ref_m, atol=1e-5)
    # The coverage and the per-view colour maps are applied in the same pass.
    coverage = rng.uniform(0, 1, (V, H, W))
    maps = np.repeat(np.eye(3, 4)[None], V, 0) + rng.normal(0, 0.1, (V, 3, 4))
    rgb, m = _launch_warp(tgt, mask, grids, device, coverage, maps)
    np.testing.assert_allclose(rgb, RC.apply_colour_transform(ref_rgb.reshape(-1, 3), maps, V).reshape(rgb.shape),
                               rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(m, ref_m * coverage, atol=1e-5)


def test_warp_flags_the_clipped_channels(rng, device):
    """The channels of the sampled target at 0 or 1 are flagged before the colour map
    (warptex/reference/colour.clipped_flags); a map does not move the flags."""
    tgt, mask, grids, _, _ = _random_case(rng, 2, 12, 16, 4)
    tgt = np.clip(tgt * 1.6 - 0.3, 0.0, 1.0)  # a fifth of the channels at each bound
    maps = np.repeat(np.eye(3, 4)[None], 2, 0) * 0.7
    for g in (np.zeros_like(grids), grids):
        rgb, _, bits = _launch_warp(tgt, mask, g, device, colour=maps, flags=True)
        raw, _ = R.warp_targets(tgt, mask, g)
        expect = RC.clipped_flags(raw.reshape(-1, 3), 1e-4, 1.0 - 1e-4)
        near = (np.abs(raw.reshape(-1, 3) - 1e-4) < 1e-5) | (np.abs(raw.reshape(-1, 3) - (1 - 1e-4)) < 1e-5)
        same = (bits == expect) | near.any(1)  # float rounding at the thresholds aside
        assert same.all() and (bits & 7).any() and (bits >> 3).any()
        np.testing.assert_allclose(rgb, 0.7 * raw, atol=1e-5)


def test_warp_zero_grid_is_identity(rng, device):
    tgt, mask, _, _, _ = _random_case(rng, 2, 24, 40, 4)
    rgb, m = _launch_warp(tgt, mask, np.zeros((2, 4, 4, 2)), device)
    np.testing.assert_allclose(rgb, tgt, atol=1e-6)
    np.testing.assert_allclose(m, mask, atol=1e-6)


def test_warp_constant_grid_is_shift(rng, device):
    V, H, W, g, dx, dy = 2, 24, 40, 8, 3, -2
    tgt, mask, _, _, _ = _random_case(rng, V, H, W, g)
    grids = np.zeros((V, g, g, 2))
    grids[..., 0], grids[..., 1] = dx, dy
    rgb, m = _launch_warp(tgt, mask, grids, device)
    # output pixel (y, x) reads target (y + dy, x + dx); rows/columns shifted in from outside read
    # the clamped edge in colour and 0 in the mask
    np.testing.assert_allclose(rgb[:, 2:, :-3], tgt[:, :-2, 3:], atol=1e-6)
    np.testing.assert_allclose(m[:, 2:, :-3], mask[:, :-2, 3:], atol=1e-6)
    np.testing.assert_allclose(rgb[:, 2:, -3:], tgt[:, :-2, -1:].repeat(3, 2), atol=1e-6)
    assert np.all(m[:, :2] == 0) and np.all(m[:, :, -3:] == 0)


@pytest.mark.parametrize("V,H,W,g", SIZES)
@pytest.mark.parametrize("ycocg,use_unc", [(1, 1), (0, 0)])
def test_grid_pixel_gradient_matches_reference(V, H, W, g, ycocg, use_unc, rng, device):
    tgt, mask, grids, image, s = _random_case(rng, V, H, W, g)
    weights = YCOCG_W if ycocg else (1.0, 1.0, 1.0)
    got = _launch_pixel_gradient(image, tgt, mask, s, grids, weights, ycocg, use_unc, 1e-4, 0.5, device)
    ref = R.grid_pixel_gradient(image, tgt, mask, s, grids, weights, ycocg, use_unc, 1e-4, 0.5)
    np.testing.assert_allclose(got, ref, atol=1e-5, rtol=1e-5)
    assert np.all(got[image[..., 3] == 0] == 0)
    assert np.abs(got).max() > 0.1  # not trivially zero


def test_grid_pixel_gradient_is_the_loss_derivative(rng, device):
    """Sanity against calculus: with a small FD step (delta = 0.01 px) the kernel's central
    difference is the derivative of the loss, checked by a tiny float64 central difference of the
    numpy loss. (With the bilinear sampler a delta of 0.5 had been exact at cell centres; the
    Catmull-Rom sampler's loss is not quadratic within a cell.)"""
    V, H, W, g = 2, 20, 28, 4
    tgt, _, _, image, s = _random_case(rng, V, H, W, g)
    image[..., 3] = 1.0
    mask = np.ones((V, H, W))
    grids = np.zeros((V, g, g, 2))
    grids[0, ..., 0], grids[0, ..., 1] = 1.5, -0.5
    grids[1, ..., 0], grids[1, ..., 1] = -2.5, 2.5
    got = _launch_pixel_gradient(image, tgt, mask, s, grids, YCOCG_W, 1, 1, 1e-4, 0.01, device)
    offsets = R.upsample_grid_dense(grids, H, W)
    args = (s, YCOCG_W, 1, 1, 1e-4)
    h = 1e-6
    numeric = np.zeros_like(offsets)
    for axis in (0, 1):
        step = np.zeros(2)
        step[axis] = h
        numeric[..., axis] = (R.pixel_loss(image, tgt, offsets + step, *args)
                              - R.pixel_loss(image, tgt, offsets - step, *args)) / (2 * h)
    # keep pixels whose four samples stay inside the image (the mask weight is 1 there)
    inside = np.zeros((V, H, W), bool)
    inside[0, 2:-3, 3:-3] = True
    inside[1, 3:-4, 4:-4] = True
    np.testing.assert_allclose(got[inside], numeric[inside], atol=5e-4, rtol=1e-3)  # float32 at a 0.01 px step


def test_grid_pixel_gradient_mask_weight(rng, device):
    """Pixels whose FD samples touch invalid target pixels fade out instead of being rewarded."""
    V, H, W, g = 1, 16, 16, 4
    tgt, _, _, image, s = _random_case(rng, V, H, W, g)
    image[..., 3] = 1.0
    mask = np.ones((V, H, W))
    mask[:, :, 8:] = 0.0
    grids = np.zeros((V, g, g, 2))
    got = _launch_pixel_gradient(image, tgt, mask, s, grids, YCOCG_W, 1, 1, 1e-4, 0.5, device)
    full = _launch_pixel_gradient(image, tgt, np.ones_like(mask), s, grids, YCOCG_W, 1, 1, 1e-4, 0.5, device)
    assert np.all(got[:, :, 8:] == 0)
    # x = 7: the +x sample at 7.5 reads the invalid column 8 with weight 1/2
    # (rows 0 and H-1 already have weight 1/2 in `full`: their y samples leave the image)
    np.testing.assert_allclose(got[:, 1:-1, 7], 0.5 * full[:, 1:-1, 7], atol=1e-6)
    np.testing.assert_allclose(got[:, :, :7], full[:, :, :7], atol=1e-6)


@pytest.mark.parametrize("V,H,W,g", SIZES + [(2, 5, 7, 8), (2, 9, 11, 1)])
@pytest.mark.parametrize("mean", [True, False])
def test_grid_downsample_matches_reference(V, H, W, g, mean, rng, device):
    pixel_grad = rng.normal(size=(V, H, W, 2))
    got, weight = _launch_downsample(pixel_grad, g, mean, device)
    ref, ref_weight = R.grid_downsample(pixel_grad, g, mean)
    np.testing.assert_allclose(weight, ref_weight, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(got, ref, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("V,H,W,g", SIZES)
def test_grid_downsample_is_transpose_of_upsample(V, H, W, g, rng, device):
    """<up(G), P> = <G, down_sum(P)> for random G, P: the exact adjoint."""
    grids = rng.normal(size=(V, g, g, 2))
    pixel_grad = rng.normal(size=(V, H, W, 2))
    down, weight = _launch_downsample(pixel_grad, g, False, device)
    lhs = (R.upsample_grid_dense(grids, H, W) * pixel_grad).sum()
    np.testing.assert_allclose((grids * down).sum(), lhs, rtol=1e-5)
    np.testing.assert_allclose(weight.sum(axis=(1, 2)), H * W, rtol=1e-6)  # partition of unity


@pytest.mark.parametrize("g", [4, 8])
def test_laplacian_smoothness_matches_reference(g, rng, device):
    V, lam = 2, 5.0
    grids = rng.normal(size=(V, g, g, 2))
    initial = rng.normal(size=(V, g, g, 2))
    grad, loss = _launch_smoothness(grids, lam, initial, device)
    np.testing.assert_allclose(loss, R.smoothness_loss(grids, lam), rtol=1e-5)
    np.testing.assert_allclose(grad, initial + R.smoothness_gradient(grids, lam), atol=1e-4, rtol=1e-5)


@pytest.mark.parametrize("g", [3, 5])
def test_smoothness_gradient_is_exact(g, rng):
    """The analytic gradient of the reference (held to the kernel above) vs finite differences of
    its loss, every node including the boundary and corners."""
    grids = rng.normal(size=(2, g, g, 2))
    analytic = R.smoothness_gradient(grids, 5.0)
    numeric = np.zeros_like(grids)
    h = 1e-6
    for index in np.ndindex(grids.shape):
        plus, minus = grids.copy(), grids.copy()
        plus[index] += h
        minus[index] -= h
        numeric[index] = (R.smoothness_loss(plus, 5.0) - R.smoothness_loss(minus, 5.0)).sum() / (2 * h)
    np.testing.assert_allclose(analytic, numeric, atol=1e-5, rtol=1e-6)
    # constant and affine fields cost nothing (interior); constant ones everywhere
    assert R.smoothness_loss(np.ones((1, g, g, 2)), 5.0)[0] == 0


def _smooth_image(xs, ys, phase):
    return np.stack([
        0.5 + 0.25 * np.sin(2 * np.pi * xs / 17.0 + phase) * np.cos(2 * np.pi * ys / 13.0),
        0.5 + 0.25 * np.sin(2 * np.pi * (xs + ys) / 19.0 + 2 * phase),
        0.5 + 0.25 * np.cos(2 * np.pi * (xs - 0.5 * ys) / 15.0 + phase),
    ], -1)


def test_recovers_known_displacement(device):
    """Target = render with its content moved by a smooth u (~2 px); Adam on the grid through the
    kernels recovers G ~ u on covered pixels.

    lr is in target pixels per step. lam is in loss-per-pixel per px^2 of Laplacian: with mean
    downsampling the photometric gradient of one node is only ~1e-3 here (colour errors ~0.1,
    w_Y = 0.1), so lam = 5 in these units would freeze the grid (residual stays ~2.3 px);
    lam = 0 reaches 0.09 px, lam = 0.01 0.23 px (its bias on this curved u)."""
    V, H, W, g, steps, lr, lam = 2, 48, 64, 8, 200, 0.1, 0.01
    ys, xs = np.meshgrid(np.arange(H, dtype=np.float64), np.arange(W, dtype=np.float64), indexing="ij")
    u = np.stack([
        np.stack([1.5 + 0.8 * np.sin(2 * np.pi * ys / 80.0), -1.0 + 0.8 * np.cos(2 * np.pi * xs / 90.0)], -1),
        np.stack([-1.8 + 0.6 * np.cos(2 * np.pi * (xs + ys) / 120.0), 1.2 + 0.5 * np.sin(2 * np.pi * xs / 70.0)], -1),
    ])
    render = np.zeros((V, H, W, 4))
    target = np.zeros((V, H, W, 3))
    for v in range(V):
        render[v, ..., :3] = _smooth_image(xs, ys, v)
        # target(q) = render(q - u(q)): the content moved by +u
        target[v] = _smooth_image(xs - u[v, ..., 0], ys - u[v, ..., 1], v)
    covered = ((xs - W / 2) / (0.42 * W)) ** 2 + ((ys - H / 2) / (0.42 * H)) ** 2 < 1
    render[..., 3] = covered

    image_wp = _arr(render, wp.vec4, device)
    target_wp = _arr(target, wp.vec3, device)
    mask_wp = wp.full(V * H * W, 1.0, dtype=float, device=device)
    s_wp = wp.zeros(V * H * W, dtype=float, device=device)
    pixel_grad = wp.zeros(V * H * W, dtype=wp.vec2, device=device)
    grid_grad = wp.zeros(V * g * g, dtype=wp.vec2, device=device)
    node_weight = wp.zeros(V * g * g, dtype=float, device=device)
    loss = wp.zeros(V, dtype=float, device=device)
    grids = np.zeros((V * g * g, 2), np.float32)
    m1, m2 = np.zeros_like(grids), np.zeros_like(grids)
    for step in range(1, steps + 1):
        grids_wp = wp.array(grids, dtype=wp.vec2, device=device)
        wp.launch(K.grid_pixel_gradient, dim=V * H * W, device=device,
                  inputs=[image_wp, target_wp, mask_wp, s_wp, grids_wp, g, H, W, wp.vec3(*YCOCG_W), 1, 0, 1e-4, 0.5],
                  outputs=[pixel_grad])
        wp.launch(K.grid_downsample, dim=V * g * g, device=device,
                  inputs=[pixel_grad, g, H, W, 1], outputs=[grid_grad, node_weight])
        loss.zero_()
        wp.launch(K.laplacian_smoothness, dim=V * g * g, device=device,
                  inputs=[grids_wp, g, lam, 0, grid_grad, loss])
        grad = grid_grad.numpy()
        m1 = 0.9 * m1 + 0.1 * grad
        m2 = 0.999 * m2 + 0.001 * grad * grad
        grids -= lr * (m1 / (1 - 0.9 ** step)) / (np.sqrt(m2 / (1 - 0.999 ** step)) + 1e-8)

    recovered = R.upsample_grid_dense(grids.reshape(V, g, g, 2), H, W)
    residual = np.linalg.norm(recovered - u, axis=-1)[:, covered]
    initial = np.linalg.norm(u, axis=-1)[:, covered]
    assert residual.mean() < 0.5, (residual.mean(), initial.mean())
    rgb, _ = _launch_warp(target, np.ones((V, H, W)), grids.reshape(V, g, g, 2), device)
    before = np.abs(target - render[..., :3])[:, covered].mean()
    after = np.abs(rgb - render[..., :3])[:, covered].mean()
    assert after < 0.3 * before


def test_grids_upload_rgba_targets_and_masks(rng, device):
    """RGBA targets are split on the device; alpha and masks are clamped to [0, 1] and multiplied;
    NaNs are counted per input (rgb in slot 0, alpha / masks in slot 1)."""
    from warptex.deformation import DeformationGrids

    V, H, W = 2, 5, 6
    rgba = rng.uniform(-0.5, 1.5, (V, H, W, 4)).astype(np.float32)
    masks = rng.uniform(-0.5, 1.5, (V, H, W)).astype(np.float32)
    grids = DeformationGrids(rgba, masks, 4, device)
    np.testing.assert_array_equal(grids.target.numpy().reshape(V, H, W, 3), rgba[..., :3])
    np.testing.assert_allclose(grids.mask.numpy().reshape(V, H, W), np.clip(rgba[..., 3], 0, 1) * np.clip(masks, 0, 1))
    assert grids.nonfinite.numpy().tolist() == [0, 0]
    alone = DeformationGrids(rgba, None, 4, device)
    np.testing.assert_array_equal(alone.mask.numpy().reshape(V, H, W), np.clip(rgba[..., 3], 0, 1))
    rgb_only = DeformationGrids(np.ascontiguousarray(rgba[..., :3]), masks, 4, device)
    np.testing.assert_array_equal(rgb_only.mask.numpy().reshape(V, H, W), np.clip(masks, 0, 1))
    bad = rgba.copy()
    bad[0, 1, 2, 1] = np.nan
    bad[1, 0, 0, 3] = np.inf
    assert DeformationGrids(bad, masks, 4, device).nonfinite.numpy().tolist() == [1, 1]


def test_move_field_matches_reference(rng, device):
    """The uncertainty's move when a camera is reframed: shifts, a zoom and a turn about a point,
    and the identity (exact)."""
    V, H, W = 4, 9, 14
    field = rng.normal(size=(V, H, W))
    turn = 0.2
    maps = np.array([[[1, 0, -1.3], [0, 1, 0.4]], [[1, 0, 2.75], [0, 1, -2.2]],
                     [[1.1 * np.cos(turn), -1.1 * np.sin(turn), 0.5], [1.1 * np.sin(turn), 1.1 * np.cos(turn), -1.0]],
                     [[1, 0, 0], [0, 1, 0]]], np.float64)
    out = wp.empty(V * H * W, dtype=float, device=device)
    wp.launch(K.move_field, dim=V * H * W, device=device,
              inputs=[_arr(field, float, device), _arr(maps[:, :, :2], wp.mat22, device),
                      _arr(maps[:, :, 2], wp.vec2, device), H, W], outputs=[out])
    got = out.numpy().reshape(V, H, W)
    assert np.allclose(got, R.move_field(field, maps), atol=1e-5)
    assert np.array_equal(got[3], field[3].astype(np.float32))

def test_only_display_images_are_clipped_at_white(device):
    """Targets within [0, 1] are flagged at white; an HDR target (any value above 1) has no upper
    bound, so its bright channels are not flagged (warptex/deformation.py CLIP_HIGH)."""
    from warptex.deformation import DeformationGrids

    tgt = np.full((1, 4, 4, 3), 0.5, np.float32)
    tgt[0, 0, 0] = (1.0, 0.0, 0.5)
    ldr = DeformationGrids(tgt, None, 2, device)
    ldr.warp(wp.full(16, 1.0, dtype=float, device=device))
    assert ldr.clipped.numpy()[0] == (8 | 2)  # red at white, green at black
    hdr_tgt = tgt.copy()
    hdr_tgt[0, 3, 3] = (2.0, 0.5, 0.5)
    hdr = DeformationGrids(hdr_tgt, None, 2, device)
    hdr.warp(wp.full(16, 1.0, dtype=float, device=device))
    flags = hdr.clipped.numpy()
    assert flags[0] == 2 and not flags[1:].any()
