"""The fill of texels only untrusted pixels see (warptex/untrusted.py, kernels/trust.py; CPU backend)."""
import numpy as np
import pytest
import warp as wp

from warptex.adam import Adam
from warptex.cameras import fibonacci_cameras
from warptex.config import OptimizeConfig, preset
from warptex.engine import Renderer
from warptex.estimator import FiniteDifferenceEstimator
from warptex.kernels import trust as trust_kernels
from warptex.lights import default_light_rig
from warptex.metrics import psnr
from warptex.optimize import optimize
from warptex.procedural import default_scene
from warptex.textures import Textures
from warptex.untrusted import fill_from_sources


def pixel_trust_reference(s, s_reference, e2, e_reference, weight, level, pixels_per_view):
    """numpy kernels/trust.pixel_trust: (w u, w) per pixel,
    u = max(min(1, e^(s_ref - s)), min(1, e^(e_ref) / e^2), min(1, level / e^2))."""
    v = np.arange(len(s)) // pixels_per_view
    e2_safe = np.maximum(e2, 1e-30)
    absolute = np.where(e2 > level, level / e2_safe, 1.0)
    now = np.where(e2 > level, np.minimum(1.0, np.exp(e_reference[v]) / e2_safe), 1.0)
    u = np.maximum(np.minimum(1.0, np.exp(s_reference[v] - s)), np.maximum(now, absolute))
    return weight * u, weight


def test_pixel_trust_kernel_matches_numpy(rng):
    V, HW = 3, 40
    s = rng.uniform(-14, 0, V * HW).astype(np.float32)
    s_ref = rng.uniform(-10, -4, V).astype(np.float32)
    w = rng.random(V * HW).astype(np.float32)
    e2 = (10.0 ** rng.uniform(-7, -1, V * HW)).astype(np.float32)
    e2[:5] = 0.0
    e_ref = rng.uniform(-12, -6, V).astype(np.float32)
    num, den = wp.zeros(V * HW, dtype=wp.vec3, device="cpu"), wp.zeros(V * HW, dtype=wp.vec3, device="cpu")
    for which, out in ((0, num), (1, den)):  # one field a launch
        wp.launch(trust_kernels.pixel_trust, dim=V * HW, device="cpu",
                  inputs=[wp.array(s, device="cpu"), wp.array(s_ref, device="cpu"), wp.array(e2, device="cpu"),
                          wp.array(e_ref, device="cpu"), wp.array(w, device="cpu"), 1e-4, HW, which],
                  outputs=[out])
    ref_num, ref_den = pixel_trust_reference(s.astype(np.float64), s_ref.astype(np.float64), e2.astype(np.float64),
                                             e_ref.astype(np.float64), w, 1e-4, HW)
    for c in range(3):
        np.testing.assert_allclose(num.numpy()[:, c], ref_num, rtol=1e-5, atol=1e-7)
        np.testing.assert_array_equal(den.numpy()[:, c], w)
    u = ref_num / np.maximum(w, 1e-12)
    assert 0.05 < (u < 0.5).mean() < 0.95  # both trusted and untrusted pixels were drawn


def test_pixel_residual_kernel_matches_numpy(rng):
    P = 60
    image = rng.random((P, 4), dtype=np.float32)
    target = rng.random((P, 3), dtype=np.float32)
    w = (rng.random(P) > 0.3).astype(np.float32) * rng.random(P, dtype=np.float32)
    signed, absolute = wp.zeros(P, dtype=wp.vec3, device="cpu"), wp.zeros(P, dtype=wp.vec3, device="cpu")
    wp.launch(trust_kernels.pixel_residual, dim=P, device="cpu",
              inputs=[wp.array(image, dtype=wp.vec4, device="cpu"), wp.array(target, dtype=wp.vec3, device="cpu"),
                      wp.array(w, device="cpu")], outputs=[signed, absolute])
    ref = (image[:, :3] - target) * w[:, None]  # numpy reference
    np.testing.assert_allclose(signed.numpy(), ref, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(absolute.numpy(), np.abs(ref), rtol=1e-6, atol=1e-7)


def test_fill_from_sources_keeps_the_rest_and_interpolates():
    h, w = 24, 32
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    ramp = np.stack([x / w, y / h, 0.5 + 0 * x], -1)
    image = ramp.copy()
    source = np.zeros((h, w), bool)
    source[4:20, 4:28] = True
    target = np.zeros((h, w), bool)
    target[8:14, 10:20] = True  # a hole inside the sources
    source &= ~target
    target[0, 0] = True  # no source reaches it through targets: kept
    image[target] = [1.0, 0.0, 1.0]  # what the fill must replace
    out, done = fill_from_sources(image, source, target)
    assert done.sum() == target.sum() - 1 and not done[0, 0] and not (done & ~target).any()
    untouched = ~target
    untouched[0, 0] = True
    np.testing.assert_array_equal(out[untouched], image[untouched].astype(np.float32))
    hole = target.copy()
    hole[0, 0] = False
    # A linear field is harmonic: the fill of the hole comes back near it, and within the sources' range.
    assert np.abs(out[hole] - ramp[hole]).max() < 0.03, np.abs(out[hole] - ramp[hole]).max()
    assert out[hole].min() >= ramp[source].min() - 1e-6 and out[hole].max() <= ramp[source].max() + 1e-6
    # A constant stays that constant exactly; no target or no source: nothing changes.
    const = np.full((h, w), 0.25)
    np.testing.assert_allclose(fill_from_sources(const, source, target)[0][hole], 0.25, atol=1e-7)
    assert not fill_from_sources(image, source, np.zeros_like(target))[1].any()
    assert not fill_from_sources(image, np.zeros_like(source), target)[1].any()


@pytest.fixture(scope="module")
def renderer():
    return Renderer(default_scene(texture_size=48, stand=False), shader="lambert", device="cpu",
                    lights=default_light_rig("none"))


def test_texel_ratio_is_the_sampled_mean(renderer):
    """estimator.texel_ratio: sum_p S_pt a_p / sum_p S_pt b_p. With a = c b it is c on every sampled
    texel; with one view's pixels at 0 and the rest at 1, texels only that view samples get 0,
    texels the others sample too are between, and the rest 1."""
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 3, 32, 32)
    uvm = renderer.uv_map(cams)
    layout = renderer.textures.layouts["base_color"]
    P = uvm.material.shape[0]
    est = FiniteDifferenceEstimator(uvm, {"base_color": layout}, P, "cpu")
    on = (uvm.material.numpy() >= 0).astype(np.float32)
    weight = wp.array(on, dtype=float, device="cpu")
    est.texture_gradient("base_color", wp.zeros(P, dtype=wp.vec3, device="cpu"), weight, 0, 0, 0)  # W_t
    den = wp.array(np.repeat(on[:, None], 3, 1), dtype=wp.vec3, device="cpu")
    num = wp.array(np.repeat(0.3 * on[:, None], 3, 1), dtype=wp.vec3, device="cpu")
    ratio, sampled_weight = est.texel_ratio("base_color", num, den)
    sampled = sampled_weight > 0
    assert 0.1 < sampled.mean() < 1.0
    np.testing.assert_allclose(ratio[sampled], 0.3, rtol=1e-5)
    assert (ratio[~sampled] == 0).all()
    view0 = np.arange(P) < P // 3
    num = wp.array(np.repeat((on * ~view0)[:, None], 3, 1).astype(np.float32), dtype=wp.vec3, device="cpu")
    ratio, _ = est.texel_ratio("base_color", num, den)
    only0 = (ratio[sampled] < 1e-6).mean()
    assert 0.0 < only0 < 0.5 and ((ratio[sampled] > 1e-6) & (ratio[sampled] < 1 - 1e-6)).any()
    assert ratio[sampled].min() >= 0.0 and ratio[sampled].max() <= 1.0 + 1e-6
    # Per channel (all_channels): the agreement of signed responses. All pixels +1 in channel 0 and
    # -1 in channel 1: every channel's ratio is +1 / -1 (the estimator's sign zeta_c cancels).
    signs = np.repeat(on[:, None], 3, 1) * np.array([1.0, -1.0, 1.0], np.float32)
    ratio3, weight3 = est.texel_ratio("base_color", wp.array(signs, dtype=wp.vec3, device="cpu"),
                                      wp.array(np.abs(signs), dtype=wp.vec3, device="cpu"), all_channels=True)
    assert ratio3.shape == (len(ratio), 3) and (weight3[sampled] > 0).all()
    np.testing.assert_allclose(ratio3[sampled], np.broadcast_to([1.0, -1.0, 1.0], ratio3[sampled].shape), rtol=1e-5)
    # View 0 says +1, the others -1: texels only view 0 or only the others see agree fully, shared ones less.
    opposed = np.where(view0, 1.0, -1.0).astype(np.float32)[:, None] * np.repeat(on[:, None], 3, 1)
    ratio3, _ = est.texel_ratio("base_color", wp.array(opposed, dtype=wp.vec3, device="cpu"),
                                wp.array(np.abs(opposed), dtype=wp.vec3, device="cpu"), all_channels=True)
    agreement = np.abs(ratio3[sampled, 0])
    assert (agreement > 1 - 1e-5).any() and (agreement < 0.5).any() and agreement.max() <= 1 + 1e-5


def test_the_fill_takes_hallucinated_texels_and_leaves_clean_targets_alone(renderer):
    """Boxes over a fifth of every third view: the fill takes texels, and most of them are texels
    the boxes' pixels sample, far more than of the seen texels at large (the trust finds the hallucinations, not the texture's detail). On
    clean targets after a short run, where the sigmas still lag the falling errors, nothing is
    filled and the result is bit for bit the run without the fill. Both with the fill after the
    last step only and with a fill at 75% of the run as well (the default `untrusted_at`)."""
    from scipy import ndimage

    from warptex.failures import hallucinate

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 12, 48, 48)
    truth = Textures.from_scene(renderer.scene)
    clean = renderer.render_numpy(cams, truth)
    targets, boxed = clean[..., :3].copy(), np.zeros(clean.shape[:3], bool)
    for v in range(0, len(cams), 3):
        targets[v], boxed[v] = hallucinate(targets[v], clean[v, ..., 3], 0.2, "box", np.random.default_rng(v))
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    runs = {}
    for name, tgt in (("boxed", targets), ("clean", clean[..., :3])):
        for fill, at in ((0.0, 1.0), (0.25, 1.0), (0.25, 0.75)):  # 0.75: also filled before the end
            # After 120 steps some box texels still move (untrusted_pull); the bound is tested below.
            # A 48^2 map's box patches are a few texels wide: no opening (tested on its own below).
            cfg = preset("multiphase", steps=120, maps=("base_color",), untrusted_fill=fill, untrusted_at=at,
                         untrusted_pull=np.inf if at == 1.0 else 0.3, untrusted_open=0)
            runs[name, fill, at] = optimize(renderer, cams, tgt, None, cfg, textures=flat)
    assert runs["boxed", 0.0, 1.0].untrusted_texels == {}
    layout = truth.layouts["base_color"]
    h, w = int(layout.heights[0]), int(layout.widths[0])
    # Filled after the last step only, the fill's texels are the only ones that differ.
    changed = np.any(runs["boxed", 0.25, 1.0].textures.image("base_color", 0) !=
                     runs["boxed", 0.0, 1.0].textures.image("base_color", 0), axis=-1)
    assert runs["boxed", 0.25, 1.0].untrusted_texels["base_color"] == changed.sum() > 10
    np.testing.assert_array_equal(runs["boxed", 0.25, 1.0].untrusted_masks["base_color"][0], changed)
    # The texels the boxes' pixels sample (nearest texel of each pixel's uv, one texel around it).
    uvm = renderer.uv_map(cams)
    uv = uvm.uv.numpy().reshape(-1, 2)[boxed.reshape(-1) & (uvm.material.numpy() == 0)]
    under = np.zeros((h, w), bool)
    under[np.clip((uv[:, 1] * h).astype(int), 0, h - 1), np.clip((uv[:, 0] * w).astype(int), 0, w - 1)] = True
    under = ndimage.binary_dilation(under, iterations=1)
    seen = np.zeros((h, w), bool)
    uv_all = uvm.uv.numpy().reshape(-1, 2)[uvm.material.numpy() == 0]
    seen[np.clip((uv_all[:, 1] * h).astype(int), 0, h - 1), np.clip((uv_all[:, 0] * w).astype(int), 0, w - 1)] = True
    chance = (under & seen).sum() / seen.sum()
    for filled in (changed, runs["boxed", 0.25, 0.75].untrusted_masks["base_color"][0]):
        share = (filled & under).sum() / filled.sum()
        assert filled.sum() > 10 and share >= 0.8 and share > chance + 0.2, (filled.sum(), share, chance)
    for at in (1.0, 0.75):
        assert runs["clean", 0.25, at].untrusted_texels["base_color"] == 0
        np.testing.assert_array_equal(runs["clean", 0.25, at].textures["base_color"],
                                      runs["clean", 0.0, 1.0].textures["base_color"])


def test_the_pull_bound_keeps_detail_the_texture_is_still_fitting(renderer):
    """Clean targets at a rate too slow for the run (1e-3, constant, 120 steps): the texture is
    far from done, its detail still wrong the way every view says, which the trust alone takes
    for outliers (without the pull bound the fill takes a quarter or more of the seen texels and
    the fit gets worse). With the default bound (untrusted_pull 0.3) those texels are still being
    moved by their pixels: nothing is filled, and the result is bit for bit the run without the
    fill, whether the fill also runs at 75% of the run or only after it. (No opening of the
    untrusted mask, untrusted_open 0, so that the bound alone is tested.)"""
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 12, 48, 48)
    truth = Textures.from_scene(renderer.scene)
    clean = renderer.render_numpy(cams, truth)
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    runs = {}
    for key, overrides in (("off", dict(untrusted_fill=0.0)), ("no bound", dict(untrusted_pull=np.inf, untrusted_at=1.0)),
                           ("end", dict(untrusted_at=1.0)), ("default", {})):
        cfg = preset("multiphase", steps=120, maps=("base_color",), texture_lr=1e-3, lr_decay=1.0,
                     **{"untrusted_fill": 0.25, "untrusted_open": 0, **overrides})
        runs[key] = optimize(renderer, cams, clean[..., :3], None, cfg, textures=flat)
    fit = {k: psnr(renderer.render_numpy(cams, r.textures)[..., :3], clean[..., :3], clean[..., 3])
           for k, r in runs.items()}
    seen = int((runs["off"].textures["base_color"] != flat["base_color"]).reshape(-1, 3).any(1).sum())
    assert runs["no bound"].untrusted_texels["base_color"] > 0.25 * seen, (runs["no bound"].untrusted_texels, seen)
    assert fit["no bound"] < fit["off"] - 0.2, fit
    for key in ("end", "default"):
        assert runs[key].untrusted_texels == {"base_color": 0}, (key, runs[key].untrusted_texels)
        np.testing.assert_array_equal(runs[key].textures["base_color"], runs["off"].textures["base_color"])


def test_untrusted_patches_keep_patches_and_drop_lines():
    """untrusted.untrusted_patches: opened once by a 3 x 3 square, a 6 x 6 patch stays whole and
    a line one texel wide (an edge in dispute) goes; radius 0 is the mask itself."""
    from warptex.untrusted import untrusted_patches

    mask = np.zeros((24, 24), bool)
    mask[3:9, 4:10] = True
    mask[15, 2:22] = True
    mask[12:20, 18] = True
    kept = untrusted_patches(mask, 1)
    np.testing.assert_array_equal(kept[:12], mask[:12])
    assert not kept[12:].any()
    np.testing.assert_array_equal(untrusted_patches(mask, 0), mask)
    assert not untrusted_patches(mask, 3).any()  # a 6-wide patch does not survive a 7 x 7 opening


def _layout(sizes, channels):
    """A textures.MapLayout of materials of (width, height) packed in order (None: no map)."""
    from warptex.textures import MapLayout

    offsets, widths, heights, at = [], [], [], 0
    for size in sizes:
        if size is None:
            offsets.append(-1), widths.append(0), heights.append(0)
            continue
        offsets.append(at), widths.append(size[0]), heights.append(size[1])
        at += size[0] * size[1] * channels
    return MapLayout("base_color", channels, np.array(offsets, np.int64), np.array(widths, np.int32),
                     np.array(heights, np.int32), at)


def test_untrusted_mask_kernels_match_numpy(rng):
    """kernels/untrusted_mask.py against numpy: accumulate_trust over two batches is
    estimator.texel_ratio's ratio weighted as untrusted.untrusted_mask sums it; untrusted_texels is
    seen & trust < threshold & the largest channel's Adam pull (adam.Adam.pull, 0 where the clamp
    holds) < the bound; square_pass's erosions then dilations are scipy's binary_opening
    (untrusted.untrusted_patches) on each material, radius 1 and 2."""
    from warptex.kernels import untrusted_mask as mk
    from warptex.untrusted import untrusted_patches

    n, C, min_weight = 300, 3, 1e-2
    sums = np.zeros(n), np.zeros(n)
    trust_sum, trust_weight = wp.zeros(n, dtype=float, device="cpu"), wp.zeros(n, dtype=float, device="cpu")
    for _ in range(2):
        a = rng.random(n * C).astype(np.float32)
        b = (rng.random(n * C) * (rng.random(n * C) > 0.3)).astype(np.float32)  # 0: the batch does not see it
        tw = (rng.random(n) * 2).astype(np.float32)
        wp.launch(mk.accumulate_trust, dim=n, device="cpu",
                  inputs=[wp.array(a, device="cpu"), wp.array(b, device="cpu"), wp.array(tw, device="cpu"), min_weight, C],
                  outputs=[trust_sum, trust_weight])
        a0, b0 = a[::C].astype(np.float64), b[::C].astype(np.float64)
        weight = np.abs(b0) * np.maximum(tw, min_weight)
        sums[0][:] += np.where(b0 != 0, a0 / np.where(b0 != 0, b0, 1), 0) * weight
        sums[1][:] += weight
    np.testing.assert_allclose(trust_sum.numpy(), sums[0], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(trust_weight.numpy(), sums[1], rtol=1e-5, atol=1e-7)

    m = rng.normal(0, 1e-3, n * C).astype(np.float32)
    v = (m.astype(np.float64) ** 2 / rng.uniform(0.01, 1.5, n * C) ** 2).astype(np.float32)
    param = rng.random(n * C).astype(np.float32)
    param[::7], param[3::11] = 0.0, 1.0  # at the clamp
    adam = Adam(wp.array(param, device="cpu"), lo=0.0, hi=1.0)
    adam.m.assign(m), adam.v.assign(v)
    adam.t, bound, threshold = 37, 0.3, 0.6
    pull = adam.pull()  # the numpy reference of the kernel's test
    sampled = sums[1] > 0
    trust = np.where(sampled, sums[0] / np.where(sampled, sums[1], 1), 1.0)
    eligible = rng.random(n) > 0.2
    for use_pull, use_eligible in ((1, 0), (0, 1), (1, 1)):
        seen, untrusted = wp.empty(n, dtype=wp.uint8, device="cpu"), wp.empty(n, dtype=wp.uint8, device="cpu")
        count = wp.zeros(1, dtype=wp.int32, device="cpu")
        wp.launch(mk.untrusted_texels, dim=n, device="cpu",
                  inputs=[trust_sum, trust_weight, threshold, wp.array(eligible.astype(np.uint8), dtype=wp.uint8, device="cpu"),
                          use_eligible, adam.m, adam.v, adam.param, 1 - adam.beta1 ** adam.t, 1 - adam.beta2 ** adam.t,
                          adam.eps, adam.lo, adam.hi, bound, use_pull, C],
                  outputs=[seen, untrusted, count])
        expect = sampled & (trust < threshold)
        expect &= (pull.reshape(n, C).max(1) < bound) if use_pull else True
        expect &= eligible if use_eligible else True
        np.testing.assert_array_equal(seen.numpy().astype(bool), sampled)
        np.testing.assert_array_equal(untrusted.numpy().astype(bool), expect)
        assert count.numpy()[0] == expect.sum() and 0 < expect.sum() < sampled.sum()

    layout = _layout([(23, 17), None, (12, 9)], 1)
    masks = [rng.random((17, 23)) > 0.35, rng.random((9, 12)) > 0.3]
    for mask in masks:
        mask[2:8, 3:11] = True  # a patch that survives
    flat = np.concatenate([mk_.reshape(-1) for mk_ in masks]).astype(np.uint8)
    for radius in (1, 2):
        a, b = wp.array(flat, dtype=wp.uint8, device="cpu"), wp.zeros(len(flat), dtype=wp.uint8, device="cpu")
        for mat in (0, 2):
            o, w, h = int(layout.offsets[mat]), int(layout.widths[mat]), int(layout.heights[mat])
            src, dst = a, b
            for erode in [1] * radius + [0] * radius:
                wp.launch(mk.square_pass, dim=(h, w), device="cpu", inputs=[src, o, w, h, erode], outputs=[dst])
                src, dst = dst, src
        out = a.numpy().astype(bool)
        expect = np.concatenate([untrusted_patches(mk_, radius).reshape(-1) for mk_ in masks])
        np.testing.assert_array_equal(out, expect)
        assert 0 < out.sum() < flat.sum()


def test_fill_texels_matches_fill_from_sources(rng):
    """untrusted.fill_texels (kernels/fill.py) against untrusted.fill_from_sources, the numpy
    reference, on two materials of a packed map (one with no map between them): the same texels
    filled, the same values to float32 rounding, the rest untouched; a target no chain of targets
    joins to a source stays as it was."""
    from warptex.untrusted import fill_texels

    for C in (3, 1):
        layout = _layout([(20, 14), None, (9, 11)], C)
        images, seens, targets = [], [], []
        for w, h in ((20, 14), (9, 11)):
            images.append(rng.random((h, w, C)).astype(np.float32))
            seen = rng.random((h, w)) > 0.15
            target = seen & (rng.random((h, w)) > 0.55)
            target[1:5, 1:6] = seen[1:5, 1:6] = True  # a patch several rings deep
            targets.append(target), seens.append(seen)
        seens[0][10:13, 15:18] = targets[0][10:13, 15:18] = False
        targets[0][11, 16] = seens[0][11, 16] = True  # no source reaches it: kept
        data = np.concatenate([im.reshape(-1) for im in images])
        d = wp.array(data, dtype=float, device="cpu")
        seen_w = wp.array(np.concatenate([s.reshape(-1) for s in seens]).astype(np.uint8), dtype=wp.uint8, device="cpu")
        target_w = wp.array(np.concatenate([t.reshape(-1) for t in targets]).astype(np.uint8), dtype=wp.uint8, device="cpu")
        done = fill_texels(d, layout, seen_w, target_w)
        out = d.numpy()
        for k, mat in enumerate((0, 2)):
            o, w, h = int(layout.offsets[mat]), int(layout.widths[mat]), int(layout.heights[mat])
            ref, ref_done = fill_from_sources(images[k], seens[k] & ~targets[k], targets[k])
            np.testing.assert_array_equal(done[mat], ref_done)
            np.testing.assert_allclose(out[o: o + w * h * C].reshape(h, w, C), ref.reshape(h, w, C), rtol=0, atol=2e-6)
            assert 0 < ref_done.sum() < targets[k].sum() or k == 1
        assert not done[0][11, 16]


def test_the_agreement_bound_fills_a_subset(renderer):
    """`untrusted_agreement` < 1 (Python API only): only untrusted texels whose pixels' errors
    disagree are filled (untrusted.texel_agreement on the host, the kernel's `eligible`). Filled
    after the last step only, the runs are the same up to the fill, so the texels it fills are a
    subset of those filled without the bound (an opening keeps subsets), and a strict one."""
    from warptex.failures import hallucinate

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 12, 48, 48)
    truth = Textures.from_scene(renderer.scene)
    clean = renderer.render_numpy(cams, truth)
    targets = clean[..., :3].copy()
    for v in range(0, len(cams), 3):
        targets[v], _ = hallucinate(targets[v], clean[v, ..., 3], 0.2, "box", np.random.default_rng(v))
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    filled = {}
    for agreement in (1.0, 0.5):
        cfg = preset("multiphase", steps=120, maps=("base_color",), untrusted_fill=0.25, untrusted_at=1.0,
                     untrusted_pull=np.inf, untrusted_open=0, untrusted_agreement=agreement)
        filled[agreement] = optimize(renderer, cams, targets, None, cfg, textures=flat).untrusted_masks["base_color"][0]
    assert not (filled[0.5] & ~filled[1.0]).any()
    assert 0 < filled[0.5].sum() < filled[1.0].sum()  # 11 of 30 when written


def test_the_fill_is_on_by_default_and_off_in_paper_and_plain(renderer):
    """Session 31 made the fill the default: a default fit runs it (its count is reported, 0 or
    more), while `paper` (the reproduction) and `plain` (no uncertainty) never do."""
    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 32, 32)
    truth = Textures.from_scene(renderer.scene)
    targets = renderer.render_numpy(cams, truth)[..., :3]
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    ran = {}
    for name in ("multiphase", "paper", "plain"):
        cfg = preset(name, steps=12, maps=("base_color",))
        ran[name] = optimize(renderer, cams, targets, None, cfg, textures=flat).untrusted_texels
    assert OptimizeConfig().untrusted_fill == 0.25 and preset("paper").untrusted_fill == 0.0
    assert set(ran["multiphase"]) == {"base_color"}
    assert ran["paper"] == {} and ran["plain"] == {}


def test_the_fill_compares_the_render_of_the_maps_as_they_are(renderer, monkeypatch):
    """With one batch the fill reuses the batch's image instead of rendering again (a frame batch
    less at its peak): at both fills (75% of the run and after the last step) that image is the
    render of the maps as they are then, bit for bit, through the batch's current cameras (the
    targets are drawn 1.5 px off theirs, for the recentring to act on)."""
    import warptex.untrusted as untrusted
    from warptex.failures import hallucinate, shift_cameras

    cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 6, 32, 32)
    truth = Textures.from_scene(renderer.scene)
    moved, _ = shift_cameras(cams, 1.5)
    clean = renderer.render_numpy(moved, truth)
    targets = clean[..., :3].copy()
    for v in range(0, len(cams), 2):
        targets[v], _ = hallucinate(targets[v], clean[v, ..., 3], 0.3, "box", np.random.default_rng(v))
    flat = truth.copy()
    flat.data["base_color"][:] = 0.5
    seen = []
    original = untrusted.pixel_fields

    def checked(batches, render_batch, *args, **kwargs):
        for batch in batches:
            given = render_batch(batch).numpy()
            maps = {n: a.numpy().copy() for n, a in seen_params[0].items()}
            fresh = renderer.render_numpy(batch.cameras, {**truth.data, **maps})
            seen.append(np.array_equal(given.reshape(fresh.shape), fresh))
        return original(batches, render_batch, *args, **kwargs)

    seen_params = []
    original_fill = untrusted.fill_untrusted

    def fill(batches, params, *args, **kwargs):
        seen_params[:] = [params]
        return original_fill(batches, params, *args, **kwargs)

    import sys
    optimize_module = sys.modules["warptex.optimize"]  # the package's `optimize` is the function
    monkeypatch.setattr(untrusted, "pixel_fields", checked)
    monkeypatch.setattr(optimize_module, "fill_untrusted", fill)
    cfg = preset("multiphase", steps=40, maps=("base_color",), untrusted_at=0.75)
    optimize(renderer, cams, targets, clean[..., 3], cfg, textures=flat)
    assert seen == [True, True]
