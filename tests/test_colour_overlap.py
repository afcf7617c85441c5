"""The colour maps' start from the views' overlap (warptex/colour_overlap.py): gains recovered
from targets alone, despite hallucinated boxes and views that see different parts of a textured
surface; views that share nothing keep the identity; the optimizer starts from them."""
import warnings

import numpy as np

from warptex import colour_overlap
from warptex.colour_overlap import (cell_colours, cells_for, nanmedian, overlap_gains, overlap_maps,
                                     sample_stride, sampled_views)
from warptex.config import OptimizeConfig, preset
from warptex.optimize import optimize

CELLS = 8


def _surface(u, v):
    """A textured albedo over the uv square: each view's mean colour depends on where it looks."""
    return np.stack([0.2 + 0.6 * u, 0.1 + 0.5 * v * v, 0.6 - 0.4 * u * v], -1)


def _views(rng, gains, pixels=4000, box=True):
    """Per view, pixels over a window of 6 x 6 of the 8 x 8 cells of the uv square (views overlap
    but see different parts), their target the surface times the view's gains, and where `box` a
    compact region of them (1.5 x 1.5 cells) a saturated colour, as a hallucinated box is."""
    V = len(gains)
    uv = np.empty((V, pixels, 2))
    target = np.empty((V, pixels, 3))
    for k in range(V):
        lo = rng.integers(0, 3, 2) / CELLS
        uv[k] = lo + rng.uniform(0, 6 / CELLS, (pixels, 2))
        target[k] = _surface(uv[k, :, 0], uv[k, :, 1]) * np.asarray(gains[k])
        if box:
            corner = lo + rng.uniform(0, 4.5 / CELLS, 2)
            inside = ((uv[k] >= corner) & (uv[k] < corner + 1.5 / CELLS)).all(-1)
            target[k, inside] = rng.uniform(0, 1, 3)
    material = np.zeros((V, pixels), np.int32)
    valid = np.ones((V, pixels), bool)
    return uv, material, valid, target


def test_gains_recovered_despite_boxes_and_content(rng):
    gains = np.ones((12, 3))  # a third of the views cast, as the bench's colour suite does
    gains[1] = 2.0 ** 0.8  # exposure up
    gains[4] = (0.8, 1.0, 1.2)  # white balance
    gains[7] = 2.0 ** -0.6
    gains[10] = 2.0 ** -1.0
    uv, material, valid, target = _views(rng, gains)
    est = overlap_gains(cell_colours(uv, material, valid, target, CELLS, 1))
    np.testing.assert_allclose(est * gains, 1.0, atol=0.03)  # the gain brings each view to the consensus
    maps = overlap_maps(uv, material, valid, target, 1, CELLS)
    assert maps.shape == (12, 3, 4)
    np.testing.assert_allclose(maps[:, :, :3] - np.eye(3) * (1.0 / gains)[:, None, :], 0.0, atol=0.03)
    assert np.all(maps[:, :, 3] == 0.0) and np.all(maps[:, [0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1]] == 0.0)


def test_a_hue_cast_of_saturated_colours_starts_from_its_grey_gain(rng):
    """Saturated reds rotated about the grey axis (clipped at 0, as a display image is) give
    per-channel median ratios far apart, a diagonal that is not the cast: that view keeps only
    their geometric mean, while exposure and white balance views keep their three gains."""
    from warptex.failures import colour_shift

    gains = np.ones((9, 3))
    gains[1] = 2.0 ** 0.8
    gains[4] = (0.8, 1.0, 1.2)
    uv, material, valid, target = _views(rng, gains, box=False)
    u, v = uv[..., 0], uv[..., 1]
    red = np.stack([0.45 + 0.2 * u, 0.2 + 0.1 * v, 0.1 + 0.05 * u * v], -1)  # browns and reds, as the vase
    target = red * gains[:, None, :]
    hue_rng = np.random.default_rng([0, 7, 5])
    target[7], _ = colour_shift(target[7].reshape(1, -1, 3).astype(np.float32), "hue", hue_rng)
    bound = OptimizeConfig().colour_init_max_chroma
    every = overlap_gains(cell_colours(uv, material, valid, target, CELLS, 1))  # no bound
    assert every[7].max() > bound * every[7].min()  # what the diagonal alone would have started from
    est = overlap_gains(cell_colours(uv, material, valid, target, CELLS, 1), max_chroma=bound)
    np.testing.assert_allclose(est[7], np.exp(np.log(every[7]).mean()), rtol=1e-9)
    keep = np.arange(9) != 7
    np.testing.assert_array_equal(est[keep], every[keep])
    np.testing.assert_allclose(est[keep] * gains[keep], 1.0, atol=0.03)


def test_mean_colour_would_have_been_wrong(rng):
    """What the median over shared cells is for: the views' own mean colours differ by what
    part of the surface they see, here by more than the casts' tolerance."""
    gains = np.ones((6, 3))
    uv, material, valid, target = _views(rng, gains, box=False)
    means = target.mean(1)
    assert np.abs(means / np.median(means, 0) - 1).max() > 0.05
    np.testing.assert_allclose(overlap_gains(cell_colours(uv, material, valid, target, CELLS, 1)), 1.0, atol=0.01)


def test_cells_follow_the_views_pixels():
    assert [cells_for(h, w) for h, w in ((64, 64), (128, 128), (100, 300), (1024, 1024), (4, 4))] == [64, 128, 128, 512, 8]


def test_views_that_share_nothing_keep_the_identity(rng):
    V, P = 3, 500
    uv = np.stack([np.column_stack([rng.uniform(k / 3, (k + 1) / 3 - 0.01, P), rng.uniform(0, 1, P)]) for k in range(V)])
    target = rng.uniform(0.1, 0.9, (V, P, 3)) * np.array([1.0, 2.0, 0.5])[:, None, None]
    maps = overlap_maps(uv, np.zeros((V, P), np.int32), np.ones((V, P), bool), target, 1, CELLS)
    np.testing.assert_array_equal(maps, np.repeat(np.eye(3, 4)[None], V, 0))


def test_materials_and_background_keep_apart(rng):
    """Two materials with the same uv square are different cells; background pixels count nowhere."""
    uv = np.tile(rng.uniform(0, 1, (1, 2000, 2)), (2, 1, 1))
    material = np.tile(rng.integers(-1, 2, (1, 2000)).astype(np.int32), (2, 1))
    target = np.where((material == 1)[..., None], 0.8, 0.2) * np.ones(3)
    colours = cell_colours(uv, material, np.ones((2, 2000), bool), target, CELLS, 2)
    seen = np.isfinite(colours[..., 0])
    assert np.allclose(colours[:, : CELLS * CELLS][seen[:, : CELLS * CELLS]], 0.2)
    assert np.allclose(colours[:, CELLS * CELLS:][seen[:, CELLS * CELLS:]], 0.8)


def test_optimizer_starts_from_the_overlap_maps():
    """Before the first refit (colour_start of the steps; here after the run) the optimizer holds
    the overlap maps: each cast view's map takes out much of its exposure cast (12 views of 64^2,
    64 cells a side, measured: 0.52-0.61 of it in log units on view 4, 0.91-0.98 on views 1, 7
    and 10; the refits fit the rest), the others stay within 3% of the identity (at most 2.4%);
    `identity` (the default until session 23) starts at the identity."""
    from warptex.bench_quality import _cast_views
    from warptex.engine import Renderer
    from warptex.lights import default_light_rig
    from warptex.procedural import default_scene
    from warptex.synthetic import make_case

    renderer = Renderer(default_scene(texture_size=64, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    case = make_case(renderer, views=12, resolution=64, heldout=1, seed=0)
    targets = _cast_views(case.clean_train[..., :3], "exposure")  # views 1, 4, 7 and 10 cast
    assert OptimizeConfig().colour_init == "overlap"
    for init in ("identity", "overlap"):
        res = optimize(renderer, case.train, targets, case.masks,
                       preset("multiphase", steps=2, maps=("base_color",), colour_init=init, colour_start=0.99),
                       textures=case.start_textures)
        maps = res.colour_transforms
        if init == "identity":
            np.testing.assert_array_equal(maps, np.repeat(np.eye(3, 4, dtype=np.float32)[None], 12, 0))
            continue
        for v in range(12):
            m = case.masks[v] > 0.5
            cast = np.log(targets[v][m].sum(0) / case.clean_train[v, ..., :3][m].sum(0))  # log gain per channel
            left = cast + np.log(np.diag(maps[v, :, :3]))  # what the start map leaves of it
            if v % 3 == 1:
                assert np.all(np.abs(cast) > 0.3) and np.all(np.abs(left) < 0.6 * np.abs(cast)), (v, cast, left)
            else:
                np.testing.assert_allclose(left, 0.0, atol=0.03)


def test_nanmedian_is_numpys():
    """The one-sort median gives np.nanmedian's values: odd and even counts of finite values,
    slices with one value and with none (NaN), along either axis."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(9, 40, 3))
    x[rng.random(x.shape) < 0.4] = np.nan
    x[:, 5] = np.nan  # no finite value
    x[1:, 6] = np.nan  # one
    for axis in (0, 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's "All-NaN slice" for column 5
            want = np.nanmedian(x, axis)
        np.testing.assert_array_equal(nanmedian(x, axis), want)


def test_sampled_views_are_every_stride_th_pixel():
    """Up to 128 pixels a side the start reads every pixel; above, a stride brings the side to at
    most 128. The samples of a Warp array (copied strided on its device) are numpy's slice."""
    import warp as wp

    assert [sample_stride(s, s) for s in (64, 128, 129, 512, 1024)] == [1, 1, 2, 4, 8]
    assert sample_stride(1024, 512) == 6  # sqrt(H W) = 724
    V, H, W = 2, 7, 9
    rng = np.random.default_rng(0)
    uv = rng.random((V * H * W, 2)).astype(np.float32)
    rgb = rng.random((V * H * W, 3)).astype(np.float32)
    mat = rng.integers(-1, 3, V * H * W).astype(np.int32)
    for stride in (1, 2, 3):
        for host, dtype, shape in ((uv, wp.vec2, (2,)), (rgb, wp.vec3, (3,)), (mat, wp.int32, ())):
            want = host.reshape(V, H, W, *shape)[:, ::stride, ::stride].reshape(V, -1, *shape)
            np.testing.assert_array_equal(sampled_views(wp.array(host, dtype=dtype, device="cpu"), V, H, W, stride,
                                                        *shape), want)
            np.testing.assert_array_equal(sampled_views(host, V, H, W, stride, *shape), want)

            class Converts:  # an array type of another library that hands over a numpy copy
                def numpy(self):
                    return host

            np.testing.assert_array_equal(sampled_views(Converts(), V, H, W, stride, *shape), want)


def test_optimizer_strided_start_takes_out_the_casts(monkeypatch):
    """The same exposure casts as above with the views sampled every second pixel (64^2 views,
    the sample side lowered to 32): the cast views' start maps still take out much of their
    casts, the others stay near the identity."""
    from warptex.bench_quality import _cast_views
    from warptex.engine import Renderer
    from warptex.lights import default_light_rig
    from warptex.procedural import default_scene
    from warptex.synthetic import make_case

    monkeypatch.setattr(colour_overlap, "SAMPLE_SIDE", 32)
    renderer = Renderer(default_scene(texture_size=64, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    case = make_case(renderer, views=12, resolution=64, heldout=1, seed=0)
    targets = _cast_views(case.clean_train[..., :3], "exposure")
    res = optimize(renderer, case.train, targets, case.masks,
                   preset("multiphase", steps=2, maps=("base_color",), colour_init="overlap", colour_start=0.99),
                   textures=case.start_textures)
    for v in range(12):
        m = case.masks[v] > 0.5
        cast = np.log(targets[v][m].sum(0) / case.clean_train[v, ..., :3][m].sum(0))
        left = cast + np.log(np.diag(res.colour_transforms[v, :, :3]))
        if v % 3 == 1:
            assert np.all(np.abs(left) < 0.6 * np.abs(cast)), (v, cast, left)
        else:
            np.testing.assert_allclose(left, 0.0, atol=0.05)


def test_first_step_sees_the_start_maps(monkeypatch):
    """The start maps apply from the first step on (and to the uncertainty's start), not only from
    the first refit: with every cast view's map started at its cast's exact inverse, the cast
    targets give the first step the loss the uncast targets give with identity maps. Until
    session 33 the warped target cached before the maps existed was used until the first refit
    (here: never), and the two losses differed by 2.6% here (10% on Suzanne at the quick size)."""
    import importlib

    from warptex.bench_quality import _cast_views
    from warptex.engine import Renderer
    from warptex.failures import colour_shift
    from warptex.lights import default_light_rig
    from warptex.procedural import default_scene
    from warptex.synthetic import make_case

    optimize_module = importlib.import_module("warptex.optimize")  # the module, not the function
    renderer = Renderer(default_scene(texture_size=64, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    case = make_case(renderer, views=12, resolution=64, heldout=1, seed=0)
    inverse = np.repeat(np.eye(3, 4)[None], 12, 0)
    for v in range(1, 12, 3):  # the casts _cast_views draws
        _, m = colour_shift(np.zeros((1, 1, 3), np.float32), "exposure", np.random.default_rng([0, v, 5]))
        inverse[v, :, :3] = np.linalg.inv(m.astype(np.float64))
    losses = []
    for targets, maps in ((_cast_views(case.clean_train[..., :3], "exposure"), inverse),
                          (case.clean_train[..., :3], np.repeat(np.eye(3, 4)[None], 12, 0))):
        monkeypatch.setattr(optimize_module, "overlap_maps", lambda *a, maps=maps, **k: maps.copy())
        res = optimize(renderer, case.train, targets, case.masks,
                       preset("multiphase", steps=1, maps=("base_color",), colour_start=0.99),
                       textures=case.start_textures)
        losses.append(res.history["loss"][0])
    np.testing.assert_allclose(losses[0], losses[1], rtol=1e-4)


def test_clipped_channels_do_not_pull_the_texture(monkeypatch):
    """A hue cast clips 6% of its views' object pixels at 0. With the maps held at the casts'
    exact inverses, the censored loss (OptimizeConfig.censor_clipped, kernels/colour.py
    censored_error) ends where the uncast targets do (58.0 against 58.3 dB when written); compared
    two-sidedly the clipped pixels pull their texels toward the wrong colour (49.0 dB)."""
    import importlib

    from warptex.bench_quality import _cast_views
    from warptex.engine import Renderer
    from warptex.failures import colour_shift
    from warptex.lights import default_light_rig
    from warptex.procedural import default_scene
    from warptex.synthetic import make_case

    optimize_module = importlib.import_module("warptex.optimize")
    renderer = Renderer(default_scene(texture_size=64, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    case = make_case(renderer, views=12, resolution=64, heldout=1, seed=0)
    identity = np.repeat(np.eye(3, 4)[None], 12, 0)
    inverse = identity.copy()
    for v in range(1, 12, 3):
        _, m = colour_shift(np.zeros((1, 1, 3), np.float32), "hue", np.random.default_rng([0, v, 5]))
        inverse[v, :, :3] = np.linalg.inv(m.astype(np.float64))
    clean = case.clean_train[..., :3]
    cast = _cast_views(clean, "hue")
    assert (cast[1::3] <= 1e-4).any(-1)[case.masks[1::3] > 0.5].mean() > 0.03  # the case clips

    def psnr(targets, maps, censor):
        monkeypatch.setattr(optimize_module, "overlap_maps", lambda *a, **k: maps.copy())
        config = preset("multiphase", steps=60, maps=("base_color",), colour_start=0.99, texture_lr=3e-2,
                        censor_clipped=censor)
        res = optimize(renderer, case.train, targets, case.masks, config, textures=case.start_textures)
        r = renderer.render_numpy(case.train, res.textures.data)[..., :3]
        m = case.masks[..., None]
        return -10 * np.log10((((r - clean) ** 2) * m).sum() / (3 * m.sum()))

    uncast = psnr(clean, identity, True)
    censored, two_sided = psnr(cast, inverse, True), psnr(cast, inverse, False)
    assert censored > uncast - 1.0, (censored, uncast)
    assert two_sided < censored - 5.0, (two_sided, censored)
    # With refits (from half-way), they leave out the clipped pixels of the cast views alone
    # (OptimizeConfig.colour_clipped_share), and of no view of the uncast targets.
    views = []
    for targets in (clean, cast):
        monkeypatch.setattr(optimize_module, "overlap_maps", lambda *a, **k: identity.copy())
        config = preset("multiphase", steps=20, maps=("base_color",), colour_start=0.5, texture_lr=3e-2)
        views.append(optimize(renderer, case.train, targets, case.masks, config,
                              textures=case.start_textures).colour_clipped_views)
    assert not views[0].any() and (views[1] == (np.arange(12) % 3 == 1)).all(), views
