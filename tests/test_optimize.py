"""End-to-end optimizer tests on tiny scenes (CPU backend): the claims of issue 3, section 6."""
import numpy as np
import pytest

from warptex.cameras import fibonacci_cameras
from warptex.config import PRESETS, OptimizeConfig, preset
from warptex.corrupt import CorruptionConfig
from warptex.engine import Renderer
from warptex.errors import WarptexError
from warptex.lights import default_light_rig
from warptex.metrics import psnr
from warptex.optimize import optimize
from warptex.procedural import default_scene
from warptex.reference.deformation import upsample_grid_dense
from warptex.synthetic import DegradeConfig, make_case

RES = 128


@pytest.fixture(scope="module")
def renderer():
    # Lambert: no view-dependent term, so held-out views measure the texture, not the BRDF fit.
    # The point rig (--env none) the expectations below were measured with.
    return Renderer(default_scene(texture_size=64, stand=False), shader="lambert", device="cpu",
                    lights=default_light_rig("none"))


def heldout_psnr(renderer, case, textures):
    img = renderer.render_numpy(case.heldout, textures)
    ref = case.clean_heldout
    return psnr(img[..., :3], ref[..., :3], ref[..., 3])


def fast(name, **kw):
    # Small scenes start far from the target: higher rates than the paper's, decayed (documented).
    base = dict(steps=300, texture_lr=0.01, uncertainty_lr=0.03, grid_lr=0.01, maps=("base_color",),
                grid_size=16, lr_decay=0.1)
    base.update(kw)
    return preset(name, **base)


def test_presets_and_phases():
    assert set(PRESETS) == {"plain", "uncertainty", "deformation", "single_phase", "multiphase", "paper"}
    # `paper` keeps every setting of the paper's Sec. 4.1 (the reproduction stays one flag away).
    c = preset("paper")
    assert (c.steps, c.eps, c.texture_lr, c.lr_decay, c.grid_lr, c.uncertainty_lr, c.grid_size, c.smoothness,
            c.grid_solver, c.color_weights, c.ycocg, c.colour_correction, c.estimator, c.align_texture,
            c.uncertainty_start) == \
        (400, 1e-3, 1e-3, 1.0, 1e-4, 3e-3, 64, 5.0, "adam", (0.1, 1.0, 1.0), True, False, "texel", False, "view")
    assert not c.phases()[1].texture  # the paper's alignment phase fixes the texture
    # The default grid keeps the paper's node spacing (16 px) rather than its node count.
    d = OptimizeConfig()
    assert (d.grid_nodes(1024, 1024), d.grid_nodes(512, 512), d.grid_nodes(128, 128), d.grid_nodes(32, 32)) == \
        (64, 32, 8, 4)
    phases = preset("multiphase").phases()
    assert [p.name for p in phases] == ["warm-up", "alignment", "refinement"]
    assert phases[0].start == 0 and phases[-1].stop == 400
    assert phases[1].texture and not phases[1].uncertainty and phases[1].grid and not phases[0].grid
    assert len(preset("single_phase").phases()) == 1
    with pytest.raises(ValueError):
        preset("nope")


def test_clean_targets_flat_start_35db(renderer):
    case = make_case(renderer, views=12, resolution=RES, heldout=4,
                     corruption=CorruptionConfig(box_count_range=(0, 0), elastic_amplitude=0.0),
                     degrade=DegradeConfig(flat=True))
    start = heldout_psnr(renderer, case, case.start_textures)
    res = optimize(renderer, case.train, case.clean_train[..., :3], case.masks,
                   fast("plain", texture_lr=0.03), textures=case.start_textures)
    end = heldout_psnr(renderer, case, res.textures)
    assert start < 20.0
    assert end >= 35.0, end
    assert res.history["loss"][-1] < 0.05 * res.history["loss"][0]


def test_uncertainty_flags_boxes_and_beats_plain(renderer):
    case = make_case(renderer, views=12, resolution=RES, heldout=4,
                     corruption=CorruptionConfig(box_count_range=(2, 3), box_size_range=(0.1, 0.2),
                                                 elastic_amplitude=0.0))
    plain = optimize(renderer, case.train, case.targets, case.masks, fast("plain"), textures=case.start_textures)
    robust = optimize(renderer, case.train, case.targets, case.masks, fast("uncertainty"),
                      textures=case.start_textures)
    covered = case.clean_train[..., 3] > 0.5
    box = case.box_masks & covered
    s_box = robust.uncertainty[box].mean()
    s_clean = robust.uncertainty[covered & ~box].mean()
    assert s_box > s_clean + 3.0, (s_box, s_clean)  # sigma^2 at least e^3 = 20x higher on boxes
    p_plain, p_robust = heldout_psnr(renderer, case, plain.textures), heldout_psnr(renderer, case, robust.textures)
    assert p_robust > p_plain + 3.0, (p_plain, p_robust)


def _boxed_views(renderer, count, fraction):
    """`count` 48^2 views of the true texture with `fraction` of each object under boxes: (cameras,
    true textures, clean renders, targets, box masks, fully covered pixels)."""
    from warptex.failures import hallucinate
    from warptex.textures import Textures

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), count, 48, 48)
    truth = Textures.from_scene(renderer.scene)
    clean = renderer.render_numpy(cams, truth)
    targets, boxed = clean[..., :3].copy(), np.zeros(clean.shape[:3], bool)
    for v in range(len(cams)):
        targets[v], boxed[v] = hallucinate(targets[v], clean[v, ..., 3], fraction, "box", np.random.default_rng(v))
    return cams, truth, clean, targets, boxed, clean[..., 3] > 0.999


def test_flat_start_trusts_every_pixel_of_a_view_alike(renderer):
    """uncertainty_start "auto": from flat maps every pixel of a view starts at one sigma (how near
    the flat colour a pixel is says nothing about trusting it); from a textured start each pixel
    starts at its own error, so a box that disagrees with the start starts with less weight."""
    from warptex.optimize import resolve_uncertainty_start

    cams, truth, clean, targets, boxed, covered = _boxed_views(renderer, 2, 0.3)
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    assert resolve_uncertainty_start("auto", flat, ["base_color"]) == "view"
    assert resolve_uncertainty_start("auto", truth, ["base_color"]) == "pixel"
    assert resolve_uncertainty_start("pixel", flat, ["base_color"]) == "pixel"
    spread = {}
    for name, start in (("flat", flat), ("truth", truth)):
        result = optimize(renderer, cams, targets, clean[..., 3], preset("uncertainty", steps=1, maps=("base_color",)),
                          textures=start)
        s = result.uncertainty
        spread[name] = max(float(np.ptp(s[v][covered[v]])) for v in range(len(cams)))
        if name == "truth":
            assert np.median(s[covered & boxed]) > np.median(s[covered & ~boxed]) + 3.0
    assert spread["flat"] < 0.1 < 3.0 < spread["truth"], spread


def test_start_floor_is_the_inliers_level(renderer):
    """uncertainty_start "pixel" from the true texture with 60% of each view's object covered by
    one box colour: at the median with no ceiling the floor is a box pixel's error and every
    inlier starts at it; at inlier_quantile 0.25, or with the default inlier_ceiling, the inliers
    start near 0, far below the boxes."""
    cams, truth, clean, targets, boxed, covered = _boxed_views(renderer, 3, 0.6)
    s_inlier = {}
    for name, q, ceiling in (("median", 0.5, 0.0), ("quartile", 0.25, 0.0), ("ceiling", 0.5, None)):
        extra = {} if ceiling is None else {"inlier_ceiling": ceiling}
        result = optimize(renderer, cams, targets, clean[..., 3], preset("uncertainty", steps=1, inlier_quantile=q,
                                                                      maps=("base_color",), **extra), textures=truth)
        s_inlier[name] = float(np.median(result.uncertainty[covered & ~boxed]))
        s_box = float(np.median(result.uncertainty[covered & boxed]))
        if name != "median":
            assert s_inlier[name] < s_box - 3.0, (name, s_inlier, s_box)
    assert s_inlier["quartile"] < s_inlier["median"] - 5.0, s_inlier
    assert s_inlier["ceiling"] < s_inlier["median"] - 3.0, s_inlier
    assert s_inlier["ceiling"] < np.log(2 * OptimizeConfig().inlier_ceiling), s_inlier


def _clean_case_from_flat(renderer, views):
    """Clean 64^2 training views and a flat 0.5 start: the corruption is each test's own."""
    return make_case(renderer, views=views, resolution=64, heldout=2,
                     corruption=CorruptionConfig(box_count_range=(0, 0), elastic_amplitude=0.0),
                     degrade=DegradeConfig(flat=True))


def test_ceiling_keeps_the_inliers_where_half_is_hallucinated(renderer):
    """50% of each view's object under random boxes, from a flat start: held at inlier_ceiling,
    the inliers' level is not a box's error, and the texture ends closer to the truth than with
    the median alone (the bench's hallucinate suite measures the full size)."""
    from warptex.failures import hallucinate

    case = _clean_case_from_flat(renderer, views=8)
    targets = case.clean_train[..., :3].copy()
    for v in range(len(targets)):
        targets[v], _ = hallucinate(targets[v], case.clean_train[v, ..., 3], 0.5, "box", np.random.default_rng([v, 7]))
    covered = case.clean_train[..., 3]
    err = {}
    for ceiling in (0.0, OptimizeConfig().inlier_ceiling):
        res = optimize(renderer, case.train, targets, case.masks,
                       preset("uncertainty", steps=150, maps=("base_color",), inlier_ceiling=ceiling),
                       textures=case.start_textures)
        err[ceiling] = psnr(renderer.render_numpy(case.train, res.textures)[..., :3], case.clean_train[..., :3], covered)
    assert err[OptimizeConfig().inlier_ceiling] > err[0.0] + 1.0, err


def test_early_colour_maps_keep_exposure_casts_out_of_the_texture(renderer):
    """Clean targets, every third view a stop brighter or darker, from a flat start: with the
    inliers' ceiling every pixel of a cast view weighs as an outlier while its map does not hold
    its cast. From the identity start the default first fit (5% of the run) ends closer to the
    truth than one at 20% (the bench's colour suite measures the full size: Spot 37.63 -> 69.22
    dB); the overlap start (the default) holds the casts from the first step, so it ends far
    above the identity start even with the first fit at 20%. Measured here: identity 58.6 dB at
    20%, 75.4 at 5%; overlap 80.7 at 20%, 82.5 at 5% (78.3 and 83.4 before session 33 put the
    overlap start in force from the first step; tests/test_colour_overlap.py holds that fix)."""
    from warptex.bench_quality import _cast_views

    case = _clean_case_from_flat(renderer, views=6)
    targets = _cast_views(case.clean_train[..., :3], "exposure")
    covered = case.clean_train[..., 3]
    got = {}
    for init, start in (("identity", 0.2), ("identity", OptimizeConfig().colour_start), ("overlap", 0.2)):
        res = optimize(renderer, case.train, targets, case.masks,
                       preset("uncertainty", steps=400, maps=("base_color",), colour_start=start, colour_init=init),
                       textures=case.start_textures)
        got[init, start] = psnr(renderer.render_numpy(case.train, res.textures)[..., :3], case.clean_train[..., :3],
                                covered)
    assert OptimizeConfig().colour_start < 0.2 and OptimizeConfig().colour_init == "overlap"
    assert got["identity", OptimizeConfig().colour_start] > got["identity", 0.2] + 3.0, got
    assert got["overlap", 0.2] > got["identity", 0.2] + 10.0, got


def test_black_box_engine_behind_post_effect(renderer):
    """The optimizer drives an engine it cannot see inside: the Warp engine behind a numpy
    vignette and tone curve, returning numpy images."""

    class VignetteEngine:
        def __init__(self, inner):
            self.inner, self.textures = inner, inner.textures

        def _post(self, img):
            V, H, W, _ = img.shape
            y, x = np.mgrid[0:H, 0:W]
            r2 = ((x - W / 2) ** 2 + (y - H / 2) ** 2) / (W * W / 4)
            out = img.copy()
            out[..., :3] = np.sqrt(np.clip(img[..., :3], 0, None)) * (1.0 - 0.3 * r2)[None, :, :, None]
            return out

        def render(self, cameras, textures=None):
            return self._post(self.inner.render_numpy(cameras, textures))

        def uv_map(self, cameras):
            return self.inner.uv_map(cameras)

    engine = VignetteEngine(renderer)
    case = make_case(renderer, views=8, resolution=96, heldout=2,
                     corruption=CorruptionConfig(box_count_range=(0, 0), elastic_amplitude=0.0))
    targets = engine.render(case.train, case.true_textures)
    res = optimize(engine, case.train, targets[..., :3], case.masks, fast("plain", steps=150),
                   textures=case.start_textures)
    assert res.history["loss"][-1] < 0.2 * res.history["loss"][0]
    truth = case.true_textures.image("base_color", 0)
    before = np.abs(case.start_textures.image("base_color", 0) - truth).mean()
    after = np.abs(res.textures.image("base_color", 0) - truth).mean()
    assert after < 0.6 * before, (before, after)


def test_bad_inputs(renderer):
    scene = renderer.scene
    c, r = scene.bounding_sphere()
    cams = fibonacci_cameras(c, r, 2, 32, 32)
    good = np.zeros((2, 32, 32, 3), np.float32)
    with pytest.raises(WarptexError, match="targets are"):
        optimize(renderer, cams, good[:, :16], config=preset("plain", steps=1))
    bad = good.copy()
    bad[0, 0, 0, 0] = np.nan
    with pytest.raises(WarptexError, match="NaN"):
        optimize(renderer, cams, bad, config=preset("plain", steps=1))
    away = fibonacci_cameras(c + np.array([0, 0, 100.0], np.float32), r, 2, 32, 32)
    with pytest.raises(WarptexError, match="see nothing"):
        optimize(renderer, away, good, config=preset("plain", steps=1))
    with pytest.raises(WarptexError, match="unknown map"):
        optimize(renderer, cams, good, config=preset("plain", steps=1, maps=("albedo",)))


def test_grids_recover_known_displacement(renderer):
    """Targets moved by a known smooth displacement (~2-3 px): the jointly optimized grids recover
    it, and multiphase beats plain on held-out views."""
    case = make_case(renderer, views=12, resolution=RES, heldout=4,
                     corruption=CorruptionConfig(box_count_range=(0, 0), amplitude_px=3.0, amplitude_jitter=0.0,
                                                 elastic_scale=0.3))
    covered = case.clean_train[..., 3] > 0.5
    truth = np.linalg.norm(case.displacements, axis=-1)[covered].mean()
    joint = optimize(renderer, case.train, case.targets, case.masks,
                     fast("single_phase", grid_lr=0.003, uncertainty_lr=0.003), textures=case.start_textures)
    dense = upsample_grid_dense(joint.grids, RES, RES)
    residual = np.linalg.norm(dense - case.displacements, axis=-1)[covered].mean()
    assert truth > 1.0
    # The Gauss-Newton grids recover about two thirds of a 1.7 px mean displacement here (0.555 px
    # left, measured); identity grids would leave all of it.
    assert residual < 0.4 * truth, (residual, truth)
    plain = optimize(renderer, case.train, case.targets, case.masks, fast("plain"), textures=case.start_textures)
    multi = optimize(renderer, case.train, case.targets, case.masks, fast("multiphase"), textures=case.start_textures)
    p_plain, p_multi = heldout_psnr(renderer, case, plain.textures), heldout_psnr(renderer, case, multi.textures)
    assert p_multi > p_plain + 0.3, (p_plain, p_multi)


def test_views_per_step_batches(renderer):
    case = make_case(renderer, views=6, resolution=64, heldout=1,
                     corruption=CorruptionConfig(box_count_range=(0, 0), elastic_amplitude=0.0))
    res = optimize(renderer, case.train, case.clean_train[..., :3], case.masks,
                   fast("plain", steps=60, views_per_step=2), textures=case.start_textures)
    assert res.uncertainty.shape == (6, 64, 64) and res.grids.shape == (6, 16, 16, 2)
    assert np.isfinite(res.uncertainty).all()

    def error(textures):
        img = renderer.render_numpy(case.train, textures)
        return float(((img[..., :3] - case.clean_train[..., :3]) ** 2).mean())

    assert error(res.textures) < 0.7 * error(case.start_textures)
    again = optimize(renderer, case.train, case.clean_train[..., :3], case.masks,
                     fast("plain", steps=60, views_per_step=2), textures=case.start_textures)
    np.testing.assert_array_equal(again.textures["base_color"], res.textures["base_color"])  # seeded


@pytest.mark.parametrize("estimator, blur, agreement, fill", [("sampled", 0.0, 0.0, 0.0), ("texel", 0.0, 0.0, 0.0),
                                                             ("sampled", 3.0, 0.0, 0.0), ("sampled", 0.0, 2.0, 0.0),
                                                             ("sampled", 0.0, 0.0, 0.25), ("texel", 0.0, 0.0, 0.25)])
def test_unseen_texels_keep_their_start_exactly(estimator, blur, agreement, fill):
    """Issue 10 (5): texels that no pixel of any view samples (summed footprint weight W_t = 0)
    end bit for bit where they started, under the robust default preset with corrupted targets;
    the seen ones moved. With the texture gradient blurred (coarse-to-fine steps) too: the blur
    is over the seen texels only; with agreement-scaled steps (an unseen texel's spread is 0); and
    with the fill of untrusted texels, which fills seen texels only, from seen texels only."""
    import warp as wp

    from warptex.estimator import FiniteDifferenceEstimator

    # A coarse map seen magnified from two sides: the far side and the gaps between UV islands
    # are in no pixel's footprint (minified pixels reach every texel through the coarse levels).
    renderer = Renderer(default_scene(texture_size=48, stand=False), shader="lambert", device="cpu",
                        lights=default_light_rig("none"))
    case = make_case(renderer, views=2, resolution=192, heldout=1,
                     corruption=CorruptionConfig(box_count_range=(1, 2), elastic_amplitude=1.0),
                     degrade=DegradeConfig(flat=True))
    res = optimize(renderer, case.train, case.targets, case.masks,
                   preset("multiphase", steps=40, maps=("base_color",), estimator=estimator,
                          texture_gradient_blur=blur, texture_step_agreement=agreement, untrusted_fill=fill),
                   textures=case.start_textures)
    layout = case.start_textures.layouts["base_color"]
    uvm = renderer.uv_map(case.train)
    probe = FiniteDifferenceEstimator(uvm, {"base_color": layout}, uvm.material.shape[0], "cpu", estimator="texel")
    weight = wp.array((uvm.material.numpy() >= 0).astype(np.float32), dtype=float, device="cpu")
    probe.texture_gradient("base_color", weight, weight, 0, 0, 0)  # W_t: every pixel on the asset
    seen = np.repeat(probe.maps["base_color"].grad_weight.numpy() > 0, 3)
    start, end = case.start_textures["base_color"], res.textures["base_color"]
    assert 0.5 < seen.mean() < 0.99, seen.mean()  # both kinds exist (3.7% unseen here)
    np.testing.assert_array_equal(end[~seen], start[~seen])
    assert (end[seen] != start[seen]).mean() > 0.9


def test_channel_probe_and_mixing_engine(renderer, monkeypatch):
    """The sampled estimator asks the black box whether a map's channels mix: the Warp engine's
    base colour does not (per-channel responses); an engine behind a colour matrix does (summed
    responses, still unbiased), and the optimizer converges through it."""
    import importlib

    O = importlib.import_module("warptex.optimize")  # the package's `optimize` is the function
    seen = []
    probe = O._probe_channels
    monkeypatch.setattr(O, "_probe_channels", lambda *a: seen.append(probe(*a)) or seen[-1])

    class MixingEngine:
        mix = np.array([[0.8, 0.15, 0.05], [0.1, 0.8, 0.1], [0.05, 0.15, 0.8]], np.float32)

        def __init__(self, inner):
            self.inner, self.textures = inner, inner.textures

        def render(self, cameras, textures=None):
            img = self.inner.render_numpy(cameras, textures)
            img[..., :3] = img[..., :3] @ self.mix.T
            return img

        def uv_map(self, cameras):
            return self.inner.uv_map(cameras)

    case = make_case(renderer, views=6, resolution=64, heldout=1,
                     corruption=CorruptionConfig(box_count_range=(0, 0), elastic_amplitude=0.0),
                     degrade=DegradeConfig(flat=True))
    config = preset("plain", steps=120, maps=("base_color",))
    optimize(renderer, case.train, case.clean_train[..., :3], case.masks, config, textures=case.start_textures)
    engine = MixingEngine(renderer)
    targets = engine.render(case.train, case.true_textures)[..., :3]
    res = optimize(engine, case.train, targets, case.masks, config, textures=case.start_textures)
    assert seen == [{"base_color": True}, {"base_color": False}]
    assert res.history["loss"][-1] < 0.01 * res.history["loss"][0]


def test_recentre_moves_rigid_shifts_into_the_cameras(renderer):
    """Targets rendered 3 px off their cameras (principal points moved, a sharp misaligned view):
    the coarse, blurred levels find each view's shift, recentring moves it into the camera, and
    the result reports it (`camera_shifts`, with the grids in the caller's cameras again). On
    aligned targets nothing moves and the run is bit for bit the one without recentring."""
    from warptex.failures import shift_cameras

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 64, 64)
    shifted, disp = shift_cameras(cams, 3.0)
    truth = renderer.textures
    targets = renderer.render_numpy(shifted, truth)
    start = DegradeConfig(maps=("base_color",), flat=True)
    from warptex.synthetic import degrade_textures

    flat = degrade_textures(truth, start)
    # The coarse gate at the grids' own 0.2: at 64 px with 4 nodes a side, the default 0.5 leaves
    # one view of six unmoved (the benchmark measures the defaults at 128 px).
    # The silhouettes off: they would take the shift before the first step (the next test).
    # The colour maps off: these targets have no cast, and maps fitted while the views are still
    # 3 px off take up part of the misregistration (up to 0.13 from the identity with the first
    # fit at 5% of the run), which is not what this test is about (README "Per-view colour casts").
    config = preset("multiphase", steps=300, maps=("base_color",), grid_coarse_min_explained=0.2,
                    reframe_silhouettes="off", colour_correction=False)
    res = optimize(renderer, cams, targets[..., :3], targets[..., 3], config, textures=flat)
    u = disp[:, 0, 0]
    # Measured: at most 0.40 px off in any view at 64 px (the grids' own mean: 0.39 px).
    assert np.abs(res.camera_shifts - u).max() < 0.6, (res.camera_shifts, u)
    mean_grid = res.grids.reshape(6, -1, 2).mean(1)
    assert np.abs(mean_grid - u).max() < 0.6, (mean_grid, u)
    off = optimize(renderer, cams, targets[..., :3], targets[..., 3], replace_config(config, recentre_cameras=()),
                   textures=flat)
    assert not off.camera_shifts.any()

    def train_psnr(textures):
        img = renderer.render_numpy(shifted, textures)
        return psnr(img[..., :3], targets[..., :3], targets[..., 3])

    assert train_psnr(res.textures) > train_psnr(off.textures) + 0.75  # measured 33.84 against 32.22 dB

    clean = renderer.render_numpy(cams, truth)
    a = optimize(renderer, cams, clean[..., :3], clean[..., 3], preset("multiphase", steps=30, maps=("base_color",)),
                 textures=flat)
    b = optimize(renderer, cams, clean[..., :3], clean[..., 3],
                 preset("multiphase", steps=30, maps=("base_color",), recentre_cameras=(), reframe_silhouettes="off"),
                 textures=flat)
    assert not a.camera_shifts.any() and (a.camera_zooms == 1).all() and not a.camera_rolls.any()
    np.testing.assert_array_equal(a.textures["base_color"], b.textures["base_color"])


@pytest.mark.parametrize("kind", ["shift", "roll"])
def test_silhouettes_reframe_views_drawn_off_their_cameras(renderer, kind):
    """Targets drawn 3 px off their cameras (shifted, with reframe_silhouettes="shift"; or turned
    in the image plane so that the outline's farthest pixel moves 3 px, with the default
    "similarity"), sharp: before the first step each camera takes the reframing that matches the
    silhouettes, so the texture fits aligned renders throughout; the result reports it."""
    from warptex.failures import frame_cameras, shift_cameras
    from warptex.reframe import reframing_of
    from warptex.synthetic import degrade_textures

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 64, 64)
    truth = renderer.textures
    if kind == "shift":
        moved, _ = shift_cameras(cams, 3.0)
    else:
        moved, _ = frame_cameras(cams, renderer.render_numpy(cams, truth)[..., 3], "roll", 3.0)
    targets = renderer.render_numpy(moved, truth)
    flat = degrade_textures(truth, DegradeConfig(maps=("base_color",), flat=True))
    config = preset("multiphase", steps=300, maps=("base_color",), **({"reframe_silhouettes": "shift"} if kind == "shift" else {}))
    res = optimize(renderer, cams, targets[..., :3], targets[..., 3], config, textures=flat)
    off = optimize(renderer, cams, targets[..., :3], targets[..., 3], replace_config(config, reframe_silhouettes="off"),
                   textures=flat)

    def train_psnr(textures):
        img = renderer.render_numpy(moved, textures)
        return psnr(img[..., :3], targets[..., :3], targets[..., 3])

    # Measured (64 px, 300 steps): shift 46.2 dB against 33.2 with recentring alone.
    assert train_psnr(res.textures) > max(train_psnr(off.textures) + 8.0, 40.0)
    true_shift, true_zoom, true_roll = reframing_of(cams, moved)
    assert np.abs(res.camera_shifts - true_shift).max() < 0.3, (res.camera_shifts, true_shift)
    assert np.abs(res.camera_zooms - true_zoom).max() < 0.005, (res.camera_zooms, true_zoom)
    assert np.abs(res.camera_rolls - true_roll).max() < 0.006, (res.camera_rolls, true_roll)


def test_a_whole_frame_mask_is_no_outline(renderer, monkeypatch):
    """An RGB target without alpha comes with a mask of the whole frame: its edge is the frame's,
    not the object's, so the grids never compare over black and no camera is reframed on it."""
    from warptex.deformation import DeformationGrids
    from warptex.failures import shift_cameras

    calls = []
    original = DeformationGrids.coarse_images

    def spy(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(DeformationGrids, "coarse_images", spy)
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 2, 32, 32)
    moved, _ = shift_cameras(cams, 2.0)
    targets = renderer.render_numpy(moved, renderer.textures)
    config = preset("multiphase", steps=40, maps=("base_color",))
    res = optimize(renderer, cams, targets[..., :3], np.ones(targets.shape[:3], np.float32), config)
    assert not calls and not res.camera_shifts.any()
    res = optimize(renderer, cams, targets[..., :3], targets[..., 3], config)  # the object's own mask
    assert calls and np.abs(res.camera_shifts).max() > 1.0


def test_outline_anchors_an_elastic_warp(renderer):
    """Views warped elastically (3 px at 64 px): the texture fitted to all of them sits where
    their warps average, so grids aligned to the texture alone recover part of each warp; the
    outline compared over black at the finest level (grid_outline_blur) anchors them to the
    silhouettes. With it the grids recover more of the true field, and the texture fits the
    clean renders better."""
    from warptex.corrupt import corrupt_views
    from warptex.reference.deformation import upsample_grid_dense
    from warptex.synthetic import degrade_textures

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 64, 64)
    truth = renderer.textures
    clean = renderer.render_numpy(cams, truth)
    c = corrupt_views(clean[..., :3], clean[..., 3],
                      CorruptionConfig(seed=0, amplitude_px=3.0, amplitude_jitter=0.0, box_count_range=(0, 0)))
    targets, masks, field, on = c.corrupted, c.masks, c.displacements, clean[..., 3] > 0.5
    flat = degrade_textures(truth, DegradeConfig(maps=("base_color",), flat=True))
    config = preset("multiphase", steps=300, maps=("base_color",))

    def measure(cfg):
        res = optimize(renderer, cams, targets, masks, cfg, textures=flat)
        g = upsample_grid_dense(res.grids, 64, 64)
        recovery = 1 - np.sqrt(((g[on] - field[on]) ** 2).sum(-1).mean()) / np.sqrt((field[on] ** 2).sum(-1).mean())
        img = renderer.render_numpy(cams, res.textures)
        return recovery, psnr(img[..., :3], clean[..., :3], clean[..., 3]), res

    anchored, psnr_anchored, res = measure(config)
    free, psnr_free, _ = measure(replace_config(config, grid_outline_blur=0.0))
    # Measured (6 x 64^2, 300 steps): recovery 0.21 against 0.05, 22.80 against 21.42 dB.
    assert anchored > free + 0.05, (anchored, free)
    assert psnr_anchored > psnr_free, (psnr_anchored, psnr_free)
    assert not res.matte_erosions.any()  # the warps' own erosions differ per view: no matte correction


def test_an_eroded_matte_is_not_read_as_a_warp(renderer, monkeypatch):
    """Clean colours cut out by mattes all eroded by a pixel (background removal's edge; the
    colours premultiplied by the matte, as `warptex optimize` reads a PNG's alpha): the views
    share that erosion, so the outline comparison cuts the rendering alike and the grids stay
    put; read as a warp, it moved them along the outline."""
    import importlib

    from warptex.reference.deformation import upsample_grid_dense
    from warptex.reference.matte import move_mask_edge
    from warptex.synthetic import degrade_textures

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 64, 64)
    truth = renderer.textures
    clean = renderer.render_numpy(cams, truth)
    eroded = move_mask_edge(clean[..., 3], -1.0, 4)
    flat = degrade_textures(truth, DegradeConfig(maps=("base_color",), flat=True))
    config = preset("multiphase", steps=200, maps=("base_color",))
    on = clean[..., 3] > 0.5

    def grid_rms(res):
        g = upsample_grid_dense(res.grids, 64, 64)
        return float(np.sqrt((g[on] ** 2).sum(-1).mean()))

    targets = clean[..., :3] * eroded[..., None]
    res = optimize(renderer, cams, targets, eroded, config, textures=flat)
    assert np.abs(res.matte_erosions + 1.0).max() < 0.25, res.matte_erosions
    monkeypatch.setattr(importlib.import_module("warptex.optimize"), "shared_erosion", lambda e: 0.0)
    uncorrected = optimize(renderer, cams, targets, eroded, config, textures=flat)
    # Measured (6 x 64^2, 200 steps): erosion -1.04 px; grids 0.19 px RMS, 0.43 uncorrected (the
    # rest is the masked comparison's: the premultiplied edge is darker than the rendering's).
    assert grid_rms(res) < 0.25 and grid_rms(uncorrected) > 1.8 * grid_rms(res), (grid_rms(res), grid_rms(uncorrected))


def replace_config(config, **changes):
    from dataclasses import replace

    return replace(config, **changes)


def test_only_the_alignment_phase_blurs(renderer, monkeypatch):
    """The coarse levels align blurred images in multiphase's alignment phase only, and its
    finest level (alignment and refinement) compares the images over black, lightly blurred
    (grid_outline_blur). The presets that move the grids from the first step (one joint phase)
    align sharp, masked images: blurred, the flat start's albedo along the outline read as shifts
    (Suzanne, clean targets, quick size: `deformation` 104.64 -> 65.84 dB, grids 0.08 px, when
    the blur reached them)."""
    from warptex.deformation import DeformationGrids

    import inspect

    seen, gates = [], []
    original = DeformationGrids.gauss_newton_step
    signature = inspect.signature(original)

    def spy(self, *args, **kwargs):
        bound = signature.bind(self, *args, **kwargs)
        bound.apply_defaults()
        seen.append(bound.arguments["blur_sigma"])
        gates.append(bound.arguments["min_explained"])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(DeformationGrids, "gauss_newton_step", spy)
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 2, 32, 32)
    clean = renderer.render_numpy(cams, renderer.textures)
    for name in ("deformation", "single_phase", "multiphase"):
        seen.clear()
        gates.clear()
        optimize(renderer, cams, clean[..., :3], clean[..., 3], preset(name, steps=40, maps=("base_color",)))
        if name == "multiphase":  # alignment: one step per level, the 3 coarse ones blurred
            outline = OptimizeConfig().grid_outline_blur
            assert len(seen) == 4 + 24 and all(b > outline for b in seen[:3]) and set(seen[3:]) == {outline}, seen
            # Blurred, a shift must explain more of a node's residual before the node moves.
            assert gates[:3] == [0.5] * 3 and set(gates[3:]) == {0.2}, gates
        else:
            assert len(seen) == 40 and not any(seen), (name, max(seen))


def test_the_texture_rate_decays_to_a_fraction_in_0_1():
    """lr_decay is the final fraction of texture_lr (1 = constant): 0 would stop the texture before
    the end and above 1 would grow the rate, so both are refused in the config itself."""
    assert OptimizeConfig().lr_decay == 0.02 and preset("paper").lr_decay == 1.0
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(WarptexError, match="lr_decay"):
            OptimizeConfig(lr_decay=bad)
