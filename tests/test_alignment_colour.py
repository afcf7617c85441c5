"""The Gauss-Newton grid kernels and the per-view colour kernels held to their numpy references
(warptex/reference/deformation.py, warptex/reference/colour.py) on the CPU backend, and the
behaviour they exist for: a shift recovered, aligned targets left alone, a colour cast undone."""
import numpy as np
import pytest
import warp as wp
from scipy import ndimage

from warptex.colour import (ViewColourTransforms, hue_rotation, median_gauge, residual_energy, select_transforms,
                            solve_hue_transforms, solve_transforms)
from warptex.config import OptimizeConfig
from warptex.corrupt import apply_displacement
from warptex.deformation import DeformationGrids
from warptex.kernels import colour as CK
from warptex.kernels import deformation as DK
from warptex.reference import colour as RC
from warptex.reference import deformation as RD

V, H, W, G = 2, 24, 20, 5


def _scene(rng):
    image = np.concatenate([ndimage.gaussian_filter(rng.uniform(0, 1, (V, H, W, 3)), (0, 1.5, 1.5, 0)),
                            (rng.uniform(0, 1, (V, H, W, 1)) > 0.1).astype(np.float64)], -1).astype(np.float32)
    target = ndimage.gaussian_filter(rng.uniform(0, 1, (V, H, W, 3)), (0, 1.5, 1.5, 0)).astype(np.float32)
    mask = (rng.uniform(0, 1, (V, H, W)) > 0.05).astype(np.float32)
    grids = rng.normal(0, 0.7, (V, G, G, 2)).astype(np.float32)
    s = rng.normal(-3, 0.5, (V, H, W)).astype(np.float32)
    colour = np.repeat(np.eye(3, 4)[None], V, 0) + rng.normal(0, 0.05, (V, 3, 4))
    return image, target, mask, grids, s, colour.astype(np.float32)


@pytest.mark.parametrize("ycocg,use_uncertainty,use_colour", [(0, 0, 0), (1, 1, 0), (0, 1, 1)])
def test_normal_equations_match_reference(ycocg, use_uncertainty, use_colour, device, rng):
    image, target, mask, grids, s, colour = _scene(rng)
    P = V * H * W
    arr = lambda a, dt: wp.array(np.ascontiguousarray(a).reshape(-1, *( (4,) if dt is wp.vec4 else (3,) if dt is wp.vec3 else (2,) if dt is wp.vec2 else ())), dtype=dt, device=device)  # noqa: E731
    out = [wp.zeros(P, dtype=wp.vec2, device=device) for _ in range(5)]
    weights = (0.3, 1.0, 0.7)
    wp.launch(DK.grid_pixel_normal_equations, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(target, wp.vec3), arr(mask, float), arr(s, float), arr(grids, wp.vec2),
                      G, H, W, wp.vec3(*weights), ycocg, use_uncertainty, 1e-6, 0.7,
                      wp.array(colour.reshape(-1), dtype=float, device=device), use_colour],
              outputs=out)
    ref = RD.grid_pixel_normal_equations(image, target, mask, s, grids, weights, ycocg, use_uncertainty, 1e-6, 0.7,
                                         colour if use_colour else None)
    assert len(ref) == len(out)
    for got, exp in zip(out, ref):
        exp = exp.reshape(-1, 2)
        np.testing.assert_allclose(got.numpy(), exp, rtol=2e-4, atol=2e-5 * np.abs(exp).max())


def test_gauss_newton_step_matches_reference(device, rng):
    n = V * G * G
    b = rng.normal(0, 1, (n, 2)).astype(np.float32)
    h = np.abs(rng.normal(1, 0.5, (n, 2))).astype(np.float32)
    c = np.stack([rng.normal(0, 0.2, n), np.abs(rng.normal(3, 1, n))], -1).astype(np.float32)
    c[:3, 1] = 0.0  # no residual energy: no move
    curv = rng.normal(0, 0.1, (n, 2)).astype(np.float32)
    grids = rng.normal(0, 1, (n, 2)).astype(np.float32)
    g = wp.array(grids, dtype=wp.vec2, device=device)
    vec = lambda a: wp.array(a, dtype=wp.vec2, device=device)  # noqa: E731
    # gain terms consistent with a positive semi-definite 3 x 3 system: per node a few samples
    J = rng.normal(0, 1, (n, 6, 2))
    tv = rng.normal(0, 1, (n, 6))
    gain = np.einsum("nki,nk->ni", J, tv).astype(np.float32)
    h_g = np.stack([np.einsum("nk,nk->n", J[..., 0], J[..., 0]), np.einsum("nk,nk->n", J[..., 1], J[..., 1])], -1)
    ev = rng.normal(0, 1, (n, 6))
    c_g = np.stack([np.einsum("nk,nk->n", J[..., 0], J[..., 1]), np.einsum("nk,nk->n", ev, ev)], -1).astype(np.float32)
    b_g = np.einsum("nki,nk->ni", J, ev).astype(np.float32)
    gain_energy = np.stack([(tv * tv).sum(1), (tv * ev).sum(1)], -1).astype(np.float32)
    gain_energy[4, 0] = 0.0  # a black target: no gain to fit
    cases = [(b, h, c, 0.0, 0.0, None), (b, h, c, 0.05, 0.0, None), (b, h, c, 0.0, 2.0, None),
             (b_g, h_g.astype(np.float32), c_g, 0.0, 0.0, (gain, gain_energy))]
    for bb, hh, cc, decay, floor, gains in cases:
        g = wp.array(grids, dtype=wp.vec2, device=device)
        gv, gev = gains if gains else (np.zeros_like(b), np.zeros_like(b))
        wp.launch(DK.grid_gauss_newton_step, dim=n, device=device,
                  inputs=[vec(bb), vec(hh), vec(cc), vec(curv), 0.5, 0.1, 0.2, 0.8, decay, floor, vec(gv), vec(gev),
                          int(gains is not None)], outputs=[g])
        exp = RD.grid_gauss_newton_step(grids, bb, hh, cc, curv, 0.5, 0.1, 0.2, 0.8, decay, floor,
                                        *(gains if gains else (None, None)))
        np.testing.assert_allclose(g.numpy(), exp, rtol=1e-4, atol=1e-5)
        if floor:  # the floor only ever holds nodes back: a smaller data step than without it
            free = RD.grid_gauss_newton_step(grids, b, h, c, curv, 0.5, 0.1, 0.2, 0.8, decay, 0.0)
            base = grids - curv * (0.5 / 64)
            moved, moved_free = np.linalg.norm(exp - base, axis=1), np.linalg.norm(free - base, axis=1)
            assert np.all(moved <= moved_free + 1e-9) and np.any(moved < moved_free - 1e-3)
    g = wp.array(grids, dtype=wp.vec2, device=device)
    wp.launch(DK.grid_gauss_newton_step, dim=n, device=device,
              inputs=[vec(b), vec(h), vec(c), vec(curv), 0.5, 0.1, 0.2, 0.8, 0.05, 0.0, vec(np.zeros_like(b)),
                      vec(np.zeros_like(b)), 0], outputs=[g])
    # The decay is what moves the no-evidence nodes (energy 0): back toward 0.
    np.testing.assert_allclose(g.numpy()[:3], grids[:3] * 0.95 - curv[:3] * (0.5 / 64), rtol=1e-5, atol=1e-6)


def _textured(rng, size=48):
    return ndimage.gaussian_filter(rng.uniform(0, 1, (size, size, 3)), (2, 2, 0)).astype(np.float32)


def test_gauss_newton_recovers_a_shift_and_leaves_aligned_targets_alone(device, rng):
    img = _textured(rng)
    image = wp.array(np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], -1).reshape(-1, 4),
                     dtype=wp.vec4, device=device)
    s = wp.zeros(img.shape[0] * img.shape[1], dtype=float, device=device)
    shift = np.array([1.2, -0.8], np.float32)
    for target, expected in ((apply_displacement(img, np.broadcast_to(shift, img.shape[:2] + (2,))), shift),
                             (img, np.zeros(2, np.float32))):
        grids = DeformationGrids(target[None], None, 4, device)
        for _ in range(6):
            grids.gauss_newton_step(image, s, wp.vec3(1.0, 1.0, 1.0), 0, 0, 1e-6, 1.0, 0.5, 0.1, 0.2, 2.0)
        inner = grids.offsets_numpy()[0, 1:3, 1:3].reshape(-1, 2)
        np.testing.assert_allclose(inner, np.broadcast_to(expected, inner.shape), atol=0.1)


def test_noise_floor_keeps_grids_still_on_a_sub_quantization_residual(device, rng):
    """A residual far below an 8-bit step is a texture's last error, not evidence: without the
    floor the scale-free gate follows even a 0.002 px shift; with the default floor the grid stays
    put, while a real 1 px shift is still recovered in full."""
    img = _textured(rng)
    image = wp.array(np.concatenate([img, np.ones(img.shape[:2] + (1,), np.float32)], -1).reshape(-1, 4),
                     dtype=wp.vec4, device=device)
    s = wp.zeros(img.shape[0] * img.shape[1], dtype=float, device=device)

    def fit(shift, floor):
        target = apply_displacement(img, np.broadcast_to(np.float32([shift, 0.0]), img.shape[:2] + (2,)))
        grids = DeformationGrids(target[None], None, 4, device)
        for _ in range(6):
            grids.gauss_newton_step(image, s, wp.vec3(1.0, 1.0, 1.0), 0, 0, 1e-6, 1.0, 0.5, 0.1, 0.2, 2.0,
                                    noise_floor=floor)
        return grids.offsets_numpy()[0, 1:3, 1:3, 0].mean()

    floor = OptimizeConfig().grid_noise_floor
    assert fit(0.002, 0.0) > 0.001
    assert abs(fit(0.002, floor)) < 0.2 * abs(fit(0.002, 0.0))
    assert fit(1.0, floor) == pytest.approx(1.0, abs=0.1)


def test_gain_keeps_a_brightness_difference_from_moving_the_grid(device):
    """A rendering 30% darker than its aligned target on a smooth shading ramp (a texture still
    wrong on a nearly uniform albedo): a shift along the ramp explains much of it, a gain all of
    it. With the gain fitted the grid stays put; a real shift of the same ramp is still found."""
    H_, W_ = 32, 48
    y, x = np.mgrid[0:H_, 0:W_]
    dome = 0.2 + 0.6 * (1 - ((x - W_ / 2) / W_) ** 2 - ((y - H_ / 2) / H_) ** 2)  # a shaded sphere's shape
    ramp = np.repeat(dome[..., None], 3, -1).astype(np.float32)
    s = wp.zeros(H_ * W_, dtype=float, device=device)

    def fit(render, target, gain):
        image = wp.array(np.concatenate([render, np.ones((H_, W_, 1), np.float32)], -1).reshape(-1, 4),
                         dtype=wp.vec4, device=device)
        grids = DeformationGrids(target[None], None, 3, device)
        for _ in range(6):
            grids.gauss_newton_step(image, s, wp.vec3(1.0, 1.0, 1.0), 0, 0, 1e-6, 1.0, 0.5, 0.1, 0.2, 2.0,
                                    noise_floor=1e-7, gain=gain)
        return grids.offsets_numpy()[0]

    assert np.abs(fit(0.7 * ramp, ramp, False)[..., 0]).max() > 4.0  # without the gain: pixels off
    np.testing.assert_allclose(fit(0.7 * ramp, ramp, True), 0.0, atol=1e-3)
    shifted = apply_displacement(ramp, np.broadcast_to(np.float32([1.0, 0.0]), (H_, W_, 2)))
    np.testing.assert_allclose(fit(ramp, shifted, True)[..., 0], 1.0, atol=0.1)


def test_colour_kernels_match_reference(device, rng):
    P = V * H * W
    target = rng.uniform(0, 1, (P, 3)).astype(np.float32)
    image = rng.uniform(0, 1, (P, 4)).astype(np.float32)
    weight = rng.uniform(0, 1, P).astype(np.float32)
    weight[rng.random(P) < 0.2] = 0
    s = rng.normal(-2, 0.5, P).astype(np.float32)
    s_ref = rng.normal(-2, 0.3, V).astype(np.float32)  # c_v^2 about the median squared residual
    clipped = np.where(rng.random(P) < 0.3, rng.integers(1, 64, P), 0).astype(np.uint8)
    for use, split in ((0, 0), (1, 0), (1, 1)):
        moments = wp.zeros(V * CK.MOMENTS, dtype=float, device=device)
        part = wp.zeros(V * CK.CLIPPED_MOMENTS, dtype=float, device=device)
        wp.launch(CK.colour_moments, dim=V * 3, device=device,
                  inputs=[wp.array(target, dtype=wp.vec3, device=device), wp.array(image, dtype=wp.vec4, device=device),
                          wp.array(weight, dtype=float, device=device), wp.array(s, dtype=float, device=device),
                          wp.array(s_ref, dtype=float, device=device), use, H * W, 3,
                          wp.array(clipped, dtype=wp.uint8, device=device), split],
                  outputs=[moments, part])
        expect = RC.colour_moments(target, image, weight, s, s_ref, use, V)
        np.testing.assert_allclose(moments.numpy().reshape(V, -1), expect, rtol=2e-4)  # all pixels, split or not
        if split:  # the clipped pixels' part, summed apart, and the pixel weights the gate reads
            np.testing.assert_allclose(part.numpy().reshape(V, -1),
                                       RC.clipped_moments(target, image, weight, s, s_ref, use, V, clipped), rtol=2e-4)
        else:
            assert not part.numpy().any()


def test_colour_fit_corrects_the_odd_view_and_keeps_the_majority():
    """Three views agree, one is 1.5x brighter: the fitted maps (with the median gauge) undo the
    odd view's cast and leave the others at the identity."""
    rng = np.random.default_rng(3)
    render = rng.uniform(0.05, 0.6, (4, 500, 3))
    targets = render.copy()
    targets[2] *= 1.5
    moments = RC.colour_moments(targets.reshape(-1, 3), np.concatenate([render, np.ones((4, 500, 1))], -1).reshape(-1, 4),
                                np.ones(2000), np.zeros(2000), np.full(4, 50.0), 0, 4)
    maps = median_gauge(solve_transforms(moments, 1e-4))
    np.testing.assert_allclose(maps[[0, 1, 3]], np.repeat(np.eye(3, 4)[None], 3, 0), atol=1e-3)
    np.testing.assert_allclose(maps[2][:, :3], np.eye(3) / 1.5, atol=1e-3)
    linear = median_gauge(solve_transforms(moments, 1e-4, offset=False))  # the default model
    np.testing.assert_allclose(linear[2][:, :3], np.eye(3) / 1.5, atol=1e-3)
    assert np.all(linear[..., 3] == 0)


def _hue(degrees):
    k = np.ones(3) / np.sqrt(3)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.deg2rad(degrees)
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx


def test_cross_terms_only_where_they_explain_the_residual(rng):
    """A nearly grey view with a brightness error (as a texture still wrong leaves) gets a
    diagonal map: its colours do not determine the cross terms. A hue-rotated colourful view
    gets the full inverse rotation. (Not covered, and a known limit: independent per-channel
    noise on a grey view lets a map that averages the channels explain more, so it gets cross
    terms.)
    the residual energy from the moments equals the one summed over the pixels."""
    render = np.repeat(rng.uniform(0.05, 0.8, (2, 400, 1)), 3, -1) * (1 + rng.normal(0, 0.01, (2, 400, 3)))
    render[1] = rng.uniform(0.05, 0.8, (400, 3))
    target = render + rng.normal(0, 0.01, render.shape[:2] + (1,))
    target[1] = render[1] @ _hue(30).T
    image = np.concatenate([render, np.ones((2, 400, 1))], -1).reshape(-1, 4)
    scale = np.log(9 * np.median(((target - render) ** 2).sum(-1), 1) + 1e-12)  # as the optimizer's
    moments = RC.colour_moments(target.reshape(-1, 3), image, np.ones(800), np.zeros(800), scale, 0, 2)
    maps = select_transforms(moments, 1e-6, 1e-5, False, 0.2)
    off = ~np.eye(3, dtype=bool)
    assert np.abs(maps[0][:, :3][off]).max() < 1e-5
    assert np.abs(solve_transforms(moments, 1e-6, False, 1e-5)[0][:, :3][off]).max() > 1e-4  # what it avoided
    np.testing.assert_allclose(maps[1][:, :3], _hue(-30), atol=0.02)
    full = solve_transforms(moments, 1e-6, False, 1e-5)
    w = 1.0 / (1.0 + ((target - render) ** 2).sum(-1) / np.exp(scale)[:, None])  # the fit's Cauchy weights
    direct = [(w[v] * ((target[v] @ full[v][:, :3].T - render[v]) ** 2).sum(-1)).sum() for v in range(2)]
    np.testing.assert_allclose(residual_energy(moments, full), direct, rtol=1e-6)


def test_hue_maps_undo_a_hue_cast_where_the_colours_lie_near_one_line(rng):
    """A view whose colours lie near one line (Suzanne: one grey-blue, 99% of its variance on one
    axis) does not determine a full 3 x 3 map, and no diagonal map undoes a hue rotation of it;
    the hue map (gains, then a rotation about the grey axis) is determined, and recovers the
    inverse rotation. A grey view keeps its diagonal map: a rotation about the grey axis explains
    nothing there."""
    line = np.array([0.3, 0.35, 0.5]) + rng.uniform(-1, 1, (3, 500, 1)) * np.array([0.1, 0.12, 0.2])
    render = line + rng.normal(0, 0.003, line.shape)
    render[2] = np.repeat(rng.uniform(0.05, 0.8, (500, 1)), 3, -1) * (1 + rng.normal(0, 0.01, (500, 3)))
    target = render.copy()
    target[1] = render[1] @ hue_rotation(np.deg2rad(30)).T
    target[2] = render[2] * 1.2
    image = np.concatenate([render, np.ones((3, 500, 1))], -1).reshape(-1, 4)
    scale = np.log(9 * np.median(((target - render) ** 2).sum(-1), 1) + 1e-12)
    moments = RC.colour_moments(target.reshape(-1, 3), image, np.ones(1500), np.zeros(1500), scale, 0, 3)
    undo = hue_rotation(np.deg2rad(-30))
    without = select_transforms(moments, 1e-6, 1e-5, False, 0.2)
    assert np.abs(without[1][:, :3] - undo).max() > 0.1  # what the hue maps are for
    maps = select_transforms(moments, 1e-6, 1e-5, False, 0.2, min_hue_gain=0.05)
    np.testing.assert_allclose(maps[1][:, :3], undo, atol=1e-3)
    np.testing.assert_allclose(maps[0][:, :3], np.eye(3), atol=1e-3)
    off = ~np.eye(3, dtype=bool)
    assert np.abs(maps[2][:, :3][off]).max() < 1e-5
    np.testing.assert_allclose(np.diag(maps[2][:, :3]), 1 / 1.2, atol=0.01)
    # theta = 0 is in the family: the hue map never explains less than the diagonal one.
    diagonal = solve_transforms(moments, 1e-6, False, 1e6)
    hue = solve_hue_transforms(moments, 1e-6)
    assert (residual_energy(moments, hue) <= residual_energy(moments, diagonal) + 1e-8).all()  # rounding: 1e-11


def test_hue_maps_are_pulled_toward_their_centre():
    """With no pixel evidence beyond the pull, the hue map stays at a centre it can represent."""
    rng = np.random.default_rng(3)
    render = np.repeat(rng.uniform(0.05, 0.8, (1, 300, 1)), 3, -1)  # grey: theta undetermined
    image = np.concatenate([render, np.ones((1, 300, 1))], -1).reshape(-1, 4)
    moments = RC.colour_moments(render.reshape(-1, 3), image, np.ones(300), np.zeros(300), np.zeros(1), 0, 1)
    centre = np.zeros((1, 3, 4))
    centre[0, :, :3] = hue_rotation(np.deg2rad(12))
    np.testing.assert_allclose(solve_hue_transforms(moments, 1e-6, 1.0, centre)[0], centre[0], atol=2e-3)


def test_each_refit_fits_the_whole_map_again(device, rng):
    """The refit does not depend on the maps it starts from (so a map fitted while the texture was
    wrong is not kept): from the identity and from a perturbed start it ends at the same maps,
    the odd view's exposure undone and the others at the identity."""
    views, pixels = 4, 300
    render = rng.uniform(0.05, 0.7, (views, pixels, 3))
    target = render.copy()
    target[2] *= 1.6
    image = wp.array(np.concatenate([render, np.ones((views, pixels, 1))], -1).reshape(-1, 4).astype(np.float32),
                     dtype=wp.vec4, device=device)
    ones = wp.array(np.ones(views * pixels, np.float32), dtype=float, device=device)
    zeros = wp.zeros(views * pixels, dtype=float, device=device)
    ends = []
    for start in (np.repeat(np.eye(3, 4)[None], views, 0), np.repeat(np.eye(3, 4)[None], views, 0) * 1.1):
        maps = ViewColourTransforms(views, pixels, device)
        maps.current = start.astype(np.float64)
        seen = np.einsum("vrc,vpc->vpr", start[:, :, :3], target)  # the targets through the current maps
        warped = wp.array(seen.reshape(-1, 3).astype(np.float32), dtype=wp.vec3, device=device)
        maps.refit(warped, image, ones, zeros, np.full(views, 50.0), False)
        ends.append(maps.numpy())
    np.testing.assert_allclose(ends[0], ends[1], atol=1e-4)
    np.testing.assert_allclose(ends[0][2][:, :3], np.eye(3) / 1.6, atol=1e-3)
    np.testing.assert_allclose(ends[0][[0, 1, 3]], np.repeat(np.eye(3, 4)[None], 3, 0), atol=1e-3)


def test_a_refit_that_skips_clipped_pixels_undoes_a_clipping_cast(device, rng):
    """A view of saturated colours cast by a hue rotation and clipped at 0 (as 8-bit generated
    views are): with its clipped pixels in the fit the refit's map is pulled off the cast's
    inverse; the default share gate (colour_clipped_share) leaves them out and the map lands on
    it, while the uncast views, whose few black pixels stay under the gate, keep all theirs."""
    from warptex.config import OptimizeConfig
    from warptex.reference.colour import clipped_flags

    views, pixels = 3, 600
    render = np.stack([rng.uniform(0.3, 0.6, (views, pixels)), rng.uniform(0.02, 0.2, (views, pixels)),
                       rng.uniform(0.0, 0.1, (views, pixels))], -1)  # reds and browns, like the vase
    render[0, :3, 2] = 0.0  # 0.5% of an uncast view black in blue: the asset's own texels
    cast = hue_rotation(np.deg2rad(30.0))
    target = render.copy()
    target[1] = np.clip(target[1] @ cast.T, 0.0, None)
    bits = clipped_flags(target.reshape(-1, 3), 1e-4, np.inf).astype(np.uint8)
    assert 0.2 < (bits[pixels:2 * pixels] != 0).mean() < 0.9  # the cast clips a channel of many pixels
    image = wp.array(np.concatenate([render, np.ones((views, pixels, 1))], -1).reshape(-1, 4).astype(np.float32),
                     dtype=wp.vec4, device=device)
    warped = wp.array(target.reshape(-1, 3).astype(np.float32), dtype=wp.vec3, device=device)
    flags = wp.array(bits, dtype=wp.uint8, device=device)
    ones = wp.array(np.ones(views * pixels, np.float32), dtype=float, device=device)
    zeros = wp.zeros(views * pixels, dtype=float, device=device)
    errors, skipped, default = {}, {}, OptimizeConfig().colour_clipped_share
    for share in (None, default, 0.0):
        maps = ViewColourTransforms(views, pixels, device, min_hue_gain=0.05)
        maps.refit(warped, image, ones, zeros, np.full(views, 50.0), False, clipped=flags, clipped_share=share)
        errors[share] = np.abs(maps.numpy()[1][:, :3] - np.linalg.inv(cast)).max()
        skipped[share] = maps.skipped.tolist()
    assert errors[default] < 0.02 and errors[0.0] < 0.02 and errors[None] > 0.1, errors
    assert skipped == {None: [False, False, False], default: [False, True, False], 0.0: [True, True, False]}


def test_linear_colour_maps_keep_a_misaligned_views_contrast(rng):
    """A view shifted by 6 px against a textured rendering: the misregistered pixels dilute the
    regression. The affine fit puts the view's mean in the offset and flattens all its contrast;
    the linear fit must carry the mean through A, which keeps the contrast along the mean colour
    (the brightness) whole, and only the chroma is diluted."""
    image = ndimage.gaussian_filter(rng.uniform(0, 1, (64, 64, 3)), (2, 2, 0)) * 0.8 + 0.1
    t = np.roll(image, 6, axis=1).reshape(-1, 3)
    moments = RC.colour_moments(t, np.concatenate([image, np.ones((64, 64, 1))], -1).reshape(-1, 4),
                                np.ones(64 * 64), np.zeros(64 * 64), np.full(1, 50.0), 0, 1)
    mean = t.mean(0) / np.linalg.norm(t.mean(0))
    kept = {}
    for offset in (True, False):
        m = solve_transforms(moments, 1e-3, offset=offset)[0]
        kept[offset] = np.std((t @ m[:, :3].T + m[:, 3]) @ mean) / np.std(t @ mean)
    assert kept[True] < 0.8 and kept[False] > 0.97, kept


@pytest.mark.parametrize("g,gain", [(G, 1), (1, 0), (2, 1), (7, 0)])
def test_fused_gauss_newton_step_matches_reference(g, gain, device, rng):
    """The optimizer's two-pass step (normal equations reduced per band of rows as they are
    computed, then per node with the step) equals the per-pixel normal equations averaged over
    each node's support (grid_downsample's mean) and stepped (grid_gauss_newton_step)."""
    image, target, mask, _, s, colour = _scene(rng)
    grids = rng.normal(0, 0.7, (V, g, g, 2)).astype(np.float32)
    weights = (0.3, 1.0, 0.7)
    b, h, c, gv, ge = RD.grid_pixel_normal_equations(image, target, mask, s, grids, weights, 0, 1, 1e-6, 0.7, colour)
    means = [RD.grid_downsample(a, g, True)[0] for a in (b, h, c, gv, ge)]
    curv = RD.smoothness_gradient(grids, 0.5)
    exp = RD.grid_gauss_newton_step(grids, *means[:3], curv, 0.5, 0.1, 0.2, 0.8, 0.01, 1e-7,
                                    *(means[3:] if gain else (None, None)))
    arr = lambda a, dt: wp.array(np.ascontiguousarray(a).reshape(-1, *( (4,) if dt is wp.vec4 else (3,) if dt is wp.vec3 else (2,) if dt is wp.vec2 else ())), dtype=dt, device=device)  # noqa: E731
    dg = DeformationGrids(target, mask, g, device)
    dg.offsets.assign(arr(grids, wp.vec2))
    dg.colour = type("Colour", (), {"transforms": wp.array(colour.reshape(-1), dtype=float, device=device)})()
    dg.gauss_newton_step(arr(image, wp.vec4), arr(s, float), wp.vec3(*weights), 0, 1, 1e-6, 0.7, 0.5, 0.1, 0.2, 0.8,
                         0.01, 1e-7, bool(gain))
    got = dg.offsets_numpy()
    np.testing.assert_allclose(got, exp, rtol=1e-4, atol=1e-5)
    assert np.abs(got - grids).max() > 1e-3  # the step moved something


def test_prior_pulls_the_refit_toward_where_the_maps_started():
    """colour_prior: a second ridge toward the maps' start (the overlap start). With no prior the
    fit is the old one bit for bit; a strong one keeps the start; in between, between the two."""
    rng = np.random.default_rng(5)
    render = rng.uniform(0.05, 0.6, (2, 400, 3))
    targets = render / 1.3  # both views 1.3x darker than the render: the data say gain 1.3
    moments = RC.colour_moments(targets.reshape(-1, 3), np.concatenate([render, np.ones((2, 400, 1))], -1).reshape(-1, 4),
                                np.ones(800), np.zeros(800), np.full(2, 50.0), 0, 2)
    centre = np.repeat(np.eye(3, 4)[None], 2, 0) * np.array([1.1, 1.0])[:, None, None]
    np.testing.assert_array_equal(solve_transforms(moments, 1e-6, False, 1e-5, 0.0, centre),
                                  solve_transforms(moments, 1e-6, False, 1e-5))
    free = solve_transforms(moments, 1e-6, False, 1e-5)[:, np.arange(3), np.arange(3)]
    np.testing.assert_allclose(free, 1.3, atol=1e-3)
    held = solve_transforms(moments, 1e-6, False, 1e-5, 1e3, centre)
    np.testing.assert_allclose(held, centre, atol=1e-3)
    mid = solve_transforms(moments, 1e-6, False, 1e-5, 0.05, centre)[:, np.arange(3), np.arange(3)]
    assert np.all((mid > np.array([[1.1], [1.0]]) + 0.01) & (mid < 1.3 - 0.01)), mid
    np.testing.assert_allclose(solve_transforms(moments, 1e-6, False, 1e-5, 1e3), np.repeat(np.eye(3, 4)[None], 2, 0),
                               atol=1e-3)  # no centre: toward the identity
    maps = ViewColourTransforms(2, 400, "cpu")
    maps.start_from(centre)
    np.testing.assert_array_equal(maps.centre, centre)


def test_colour_prior_schedule():
    """Full strength at the first refit, 0 from colour_prior_end on, and never from the identity."""
    from warptex.config import OptimizeConfig
    from warptex.optimize import _colour_prior
    c = OptimizeConfig(colour_init="overlap", colour_prior=0.05, colour_start=0.05, colour_prior_end=0.5, steps=400)
    assert _colour_prior(c, 20) == pytest.approx(0.05)
    assert _colour_prior(c, 110) == pytest.approx(0.025)
    assert _colour_prior(c, 200) == 0.0 and _colour_prior(c, 399) == 0.0
    assert _colour_prior(OptimizeConfig(colour_init="identity", colour_prior=0.05), 20) == 0.0
