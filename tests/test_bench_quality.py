"""Smoke runs of the quality suites on a tiny case (CPU backend, 4 steps): the rows each suite
promises are there, with finite metrics; `--views` reaches the case."""
import argparse
import json
import math

import numpy as np

import pytest

from warptex import bench_quality as bq

TINY = bq.QualitySize(texture=48, views=3, resolution=48, heldout=1)


@pytest.fixture(scope="module")
def case():
    return bq.quality_case(None, TINY, "cpu", overrides={"steps": 4})


def finite(rows):
    for row in rows:
        for key in ("train_psnr_masked", "heldout_psnr_masked"):
            assert math.isfinite(row[key]), (row["method"], key)


def test_hallucinate_rows_include_the_lower_quartile(case):
    rows = bq.suite_hallucinate(case, fractions=(0.5,))
    methods = [r["method"] for r in rows]
    assert methods[0] == "multiphase, clean targets"
    for mode in ("box", "paste"):
        for label in ("plain", "uncertainty", "multiphase", "multiphase, inlier quantile 0.25"):
            assert f"{label}, {mode} 50%" in methods
    finite(rows)


def test_colour_casts_on_the_standard_corruption(case):
    rows = bq.suite_colour(case)
    kinds = [r["kind"] for r in rows if r.get("kind", "").endswith("standard corruption")]
    assert kinds == ["none, standard corruption"] + [f"{k}, standard corruption"
                                                     for k in ("hue", "exposure", "white_balance", "mixed")]
    for row in rows[-5:]:
        assert row["tint"] is not None and row["tint"] >= 0
    finite(rows)


def test_matte_targets_are_cut_as_background_removal_leaves_them(case):
    """An eroded matte cuts the object's edge out of the colours (premultiplied); a dilated one
    keeps a ring of the white background, which the clean render does not have."""
    clean, coverage = case.clean_train[..., :3], case.clean_train[..., 3]
    eroded, e_mask = bq.matte_targets(case, "erode", 1)
    dilated, d_mask = bq.matte_targets(case, "dilate", 1)
    inside = coverage > 0.5
    assert e_mask.sum() < inside.sum() < d_mask.sum()
    cut = inside & (e_mask == 0)
    assert cut.any() and not eroded[cut].any()  # the edge is gone from the colours too
    ring = (d_mask == 1) & ~inside
    assert ring.any() and np.allclose(dilated[ring], 1.0)
    both = (e_mask == 1)
    np.testing.assert_allclose(eroded[both], clean[both], atol=1e-6)


def test_mattes_rows(case):
    rows = bq.suite_mattes(case, pixels=(1,))
    assert [r["method"] for r in rows] == ["multiphase, clean targets", "plain, erode 1 px", "multiphase, erode 1 px",
                                           "plain, dilate 1 px", "multiphase, dilate 1 px"]
    assert all("matte_erosion" in r for r in rows if r["method"].startswith("multiphase"))
    finite(rows)


def _record_suite_calls(monkeypatch) -> dict:
    """Replace the suites by one that records the size and overrides quality_main hands it."""
    seen = {}

    def fake_suite(name, size, device, asset=None, overrides=None, **kwargs):
        seen.update(size=size, overrides=overrides)
        return [{"asset": "default", "method": "m", "train_psnr_masked": 1.0, "heldout_psnr_masked": 1.0}]

    monkeypatch.setattr(bq, "run_quality_suite", fake_suite)
    return seen


def test_views_override_reaches_the_case(tmp_path, monkeypatch):
    seen = _record_suite_calls(monkeypatch)
    out = tmp_path / "r.json"
    args = argparse.Namespace(suite="starts", size="quick", views=7, steps=None, assets=None, out=str(out))
    bq.quality_main(args, "cpu", "cpu")
    assert seen["size"].views == 7 and seen["size"].resolution == bq.QUALITY_SIZES["quick"].resolution
    assert json.loads(out.read_text())["workload"]["views"] == 7


def test_colour_init_override_reaches_every_fit(tmp_path, monkeypatch):
    """`bench --colour-init identity`: the quality suites' fits start the colour maps at the
    identity instead of the default overlap (the case's overrides, which every fit applies), and
    the JSON says so."""
    seen = _record_suite_calls(monkeypatch)
    out = tmp_path / "r.json"
    args = argparse.Namespace(suite="colour", size="quick", views=None, steps=None, assets=None, out=str(out),
                              colour_init="identity", draws=1)
    bq.quality_main(args, "cpu", "cpu")
    assert seen["overrides"] == {"colour_init": "identity"}
    assert json.loads(out.read_text())["colour_init"] == "identity"
    args.colour_init, args.steps = None, 5
    bq.quality_main(args, "cpu", "cpu")
    assert seen["overrides"] == {"steps": 5}


def test_rates_rank_the_mean_over_corruption_draws(case, monkeypatch):
    """With draws, each multiphase row is the mean over that many corruption draws (different
    targets per draw), each draw's figure kept; plain on clean targets is fitted once."""
    calls = []

    def fake_fit(case, method, targets=None, masks=None, displacement=None, label=None, **rates):
        calls.append((method, None if targets is None else float(np.asarray(targets).sum()), rates.get("texture_lr")))
        psnr = float(len(calls))
        return {"asset": "default", "method": label, "train_psnr_masked": psnr, "heldout_psnr_masked": psnr + 0.5}

    monkeypatch.setattr(bq, "fit", fake_fit)
    rows = bq.suite_rates(case, draws=3)
    settings = 1 + len(bq.RATE_SWEEP["texture_lr"]) * len(bq.RATE_SWEEP["lr_decay"])
    assert len(rows) == 2 * settings
    first = rows[0]
    assert first["method"] == "multiphase (defaults)" and first["draws"] == 3
    assert first["draw_train_psnr"] == [1.0, 2.0, 3.0] and first["train_psnr_masked"] == 2.0
    assert first["heldout_psnr_masked"] == 2.5
    draws = {c[1] for c in calls[:3]}
    assert len(draws) == 3  # three different corrupted target sets
    plain = [c for c in calls if c[0] == "plain"]
    assert len(plain) == settings and all(c[1] is None for c in plain)
    assert "draws" not in rows[settings]


def test_colour_casts_on_the_standard_corruption_are_read_over_the_same_draws(case, monkeypatch):
    """With draws, the standard corruption's rows (unshifted and each cast) are each the mean over
    the same draws: the unshifted row and a cast's row see the same warps and boxes per draw."""
    seen = []

    def fake_fit(case, method, targets=None, masks=None, displacement=None, label=None, **_):
        seen.append((label, None if displacement is None else float(np.abs(displacement).sum())))
        psnr = float(len(seen))
        return {"asset": "default", "method": label, "train_psnr_masked": psnr, "tint": 0.0}

    monkeypatch.setattr(bq, "fit", fake_fit)
    monkeypatch.setattr(bq, "CAST_KINDS", ("hue",))
    monkeypatch.setattr(bq, "_metrics", lambda case, textures: {"train_psnr_masked": 0.0})
    monkeypatch.setattr(bq, "texture_tint", lambda case, textures: 0.0)
    monkeypatch.setattr(bq, "optimize", lambda *a, **k: type("R", (), {"textures": None})())
    rows = bq.suite_colour(case, draws=2)
    std = [r for r in rows if "standard corruption" in r["method"]]
    assert [r["method"] for r in std] == ["multiphase, standard corruption", "multiphase, standard corruption + hue"]
    assert all(r["draws"] == 2 for r in std)
    draws_unshifted = [d for label, d in seen if label == "multiphase, standard corruption"]
    draws_hue = [d for label, d in seen if label == "multiphase, standard corruption + hue"]
    assert draws_unshifted == draws_hue and len(set(draws_hue)) == 2  # two draws, the same for both rows
    assert std[1]["draw_train_psnr"] == [4.0, 5.0] and std[1]["train_psnr_masked"] == 4.5


def test_starts_rows_include_the_true_texture_under_rigid_shifts(case):
    rows = bq.suite_starts(case, shifts=(2,))
    methods = [r["method"] for r in rows]
    assert methods == ["start: asset", "multiphase from asset", "start: flat", "multiphase from flat",
                       "start: backproject", "multiphase from backproject", "multiphase from asset, rigid 2 px only"]
    assert rows[0]["train_psnr_masked"] == float("inf")  # the true texture renders the clean targets
    assert "grid_recovery" in rows[-1]


def test_rendered_shift_moves_the_view_sharply(case):
    """The rigid rows' targets: each view rendered with its principal point moved by the drawn
    shift, so a point's pixel moves by exactly u and the image is not resampled (an integer
    shift of the camera reproduces the clean render shifted by whole pixels)."""
    import numpy as np

    from warptex.failures import shift_cameras

    cams, disp = shift_cameras(case.train, 2.0)
    u = disp[:, 0, 0]
    assert np.allclose(np.linalg.norm(u, axis=1), 2.0, atol=1e-5)
    points = case.renderer.scene.positions[:5]
    before, after = case.train.project(points)[0], cams.project(points)[0]
    assert np.allclose(after - before, u[:, None], atol=1e-4)
    tgt, msk, d = bq.rendered_shift(case, 2.0)
    assert np.array_equal(d, disp) and tgt.shape == case.clean_train[..., :3].shape
    whole = case.train.shifted(np.tile([3.0, 0.0], (len(case.train), 1)))  # 3 px right: moved exactly
    moved = case.renderer.render_numpy(whole, case.true_textures)
    assert np.allclose(moved[:, :, 3:], case.clean_train[:, :, :-3], atol=1e-5)


@pytest.mark.parametrize("kind", ["zoom", "roll"])
def test_framed_views_move_the_outline_by_the_asked_pixels(case, kind):
    """The zoom and roll rows' targets: each view rendered through a reframed camera, its
    displacement the similarity about the principal point, reaching `px` at the object's
    farthest pixel; points of the asset land where the displacement says."""
    import numpy as np

    from warptex.failures import frame_cameras

    masks = case.clean_train[..., 3]
    cams, disp = frame_cameras(case.train, masks, kind, 3.0)
    on = masks > 0.5
    for v in range(len(cams)):
        assert abs(np.linalg.norm(disp[v][on[v]], axis=-1).max() - 3.0) < 1e-3
    points = case.renderer.scene.positions[:5]
    before, after = case.train.project(points)[0], cams.project(points)[0]
    A = case.train.image_map(cams)
    mapped = np.einsum("vij,vnj->vni", A[:, :, :2], before - 0.5) + A[:, None, :, 2] + 0.5
    assert np.allclose(mapped, after, atol=1e-3)
    tgt, msk, d = bq.rendered_framing(case, kind, 3.0)
    assert np.array_equal(d, disp) and tgt.shape == case.clean_train[..., :3].shape
    if kind == "zoom":
        assert not np.allclose(cams.fx, case.train.fx)
    else:
        assert np.allclose(cams.fx, case.train.fx) and not np.allclose(cams.camera_to_world, case.train.camera_to_world)
