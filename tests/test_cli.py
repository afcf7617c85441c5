"""The command line end to end: `warptex render` and `warptex optimize` in-process through
`warptex.cli.main`, every user error as one line naming the file with nothing written, and the
console entry point. One rendered dataset (3 views of 48 px) is shared by the module."""
import importlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenEXR
import pytest
from PIL import Image
from scipy import ndimage

from warptex.cameras import load_cameras
from warptex.cli import main
from warptex.errors import WarptexError
from warptex.imageio import read_image, srgb_to_linear
from warptex.jobs import read_targets
from warptex.procedural import default_scene
from warptex.scene import load_scene
from warptex.seams import dilate_gutter, island_mask, texel_coverage

VIEWS, SIZE = 3, 48
OUTPUTS = ("optimized.glb", "grids.npz", "history.json", "convergence.png", "report.html",
           "textures/base_color_0.png", "textures/base_color_0.exr", "textures/roughness_0.png",
           "textures/roughness_0.exr", "textures/metallic_0.png", "textures/metallic_0.exr")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """The default asset rendered from 3 views with EXRs: the targets of every optimize test."""
    folder = tmp_path_factory.mktemp("render") / "views"
    # Supersampled, so that the targets have fractional (anti-aliased) alpha to read back.
    code = main(["render", "default", "--views", str(VIEWS), "--resolution", str(SIZE), "--exr",
                 "--supersample", "2", "--device", "cpu", "--out", str(folder)])
    assert code == 0
    return folder


@pytest.fixture
def data(dataset, tmp_path):
    """A private copy of the dataset, for tests that break it; returns its transforms.json."""
    shutil.copytree(dataset, tmp_path / "data")
    return tmp_path / "data" / "transforms.json"


def optimize_argv(cameras, out, *extra, steps=6):
    return ["optimize", "default", "--cameras", str(cameras), "--out", str(out), "--steps", str(steps),
            "--preset", "multiphase", "--device", "cpu", "--quiet", *extra]


def edit_frames(json_path, edit):
    meta = json.loads(json_path.read_text())
    edit(meta["frames"])
    json_path.write_text(json.dumps(meta))


def assert_user_error(code, capsys, *names):
    """Exit code 2 and one stderr line `warptex: error: ...` naming every one of `names`."""
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("warptex: error: ")]
    assert len(lines) == 1, err
    for name in names:
        assert str(name) in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------------------------
# render


def test_render_writes_rgba_views_and_cameras(dataset):
    cameras, frames = load_cameras(dataset / "transforms.json")
    assert len(cameras) == VIEWS and (cameras.width, cameras.height) == (SIZE, SIZE)
    for v, frame in enumerate(frames):
        assert Path(frame["image_path"]) == (dataset / f"view_{v:03d}.png").resolve()
        png = read_image(dataset / f"view_{v:03d}.png")
        exr = read_image(dataset / f"view_{v:03d}.exr")
        assert png.shape == exr.shape == (SIZE, SIZE, 4)
        alpha = exr[..., 3]
        # alpha is the coverage: background, the asset, and anti-aliased edges between
        assert alpha.min() == 0 and alpha.max() == 1 and ((alpha > 0) & (alpha < 1)).any()
        np.testing.assert_allclose(png[..., 3], alpha, atol=0.5 / 255 + 1e-6)


def test_rendered_targets_read_back_as_the_render(dataset):
    """PNG (straight alpha) and EXR (premultiplied) both come back as the engine's premultiplied render."""
    from warptex.engine import Renderer

    cameras, frames = load_cameras(dataset / "transforms.json")
    # the CLI's engine is LDR (saturates per sample, as an 8-bit framebuffer) unless --hdr
    render = Renderer(default_scene(), supersample=2, device="cpu", ldr=True).render_numpy(cameras)
    targets, masks = read_targets(cameras, frames, dataset / "transforms.json")
    assert targets.shape == (VIEWS, SIZE, SIZE, 3) and masks.shape == (VIEWS, SIZE, SIZE)
    np.testing.assert_allclose(masks, render[..., 3], atol=0.5 / 255 + 1e-6)
    np.testing.assert_allclose(targets, render[..., :3], atol=0.02)
    exr_json = dataset.parent / "exr.json"
    meta = json.loads((dataset / "transforms.json").read_text())
    for frame in meta["frames"]:
        frame["file_path"] = "views/" + frame["file_path"].replace(".png", ".exr")
    exr_json.write_text(json.dumps(meta))
    cameras, frames = load_cameras(exr_json)
    targets, masks = read_targets(cameras, frames, exr_json)
    np.testing.assert_allclose(targets, render[..., :3], atol=1e-6)
    np.testing.assert_allclose(masks, render[..., 3], atol=1e-6)


def test_mask_path_is_the_mask_of_an_rgb_target(data):
    folder = data.parent
    for v in range(VIEWS):
        rgba = np.asarray(Image.open(folder / f"view_{v:03d}.png"))
        Image.fromarray(rgba[..., :3]).save(folder / f"rgb_{v:03d}.png")
        Image.fromarray(np.where(rgba[..., 3] > 127, 255, 0).astype(np.uint8)).save(folder / f"mask_{v:03d}.png")

    def use_masks(frames):
        for v, frame in enumerate(frames):
            frame["file_path"], frame["mask_path"] = f"rgb_{v:03d}.png", f"mask_{v:03d}.png"

    edit_frames(data, use_masks)
    cameras, frames = load_cameras(data)
    _, masks = read_targets(cameras, frames, data)
    alpha = np.stack([read_image(folder / f"view_{v:03d}.png")[..., 3] for v in range(VIEWS)])
    np.testing.assert_array_equal(masks, (alpha > 127 / 255).astype(np.float32))


def test_the_first_bad_frame_is_the_error_though_frames_are_read_in_threads(data):
    """read_targets reads the frames in threads; with two bad frames the error names the first."""
    folder = data.parent
    Image.fromarray(np.zeros((SIZE, SIZE, 4), np.uint8)).save(folder / "empty.png")  # alpha 0 everywhere

    def break_two(frames):
        frames[1]["file_path"] = "empty.png"
        frames[2]["file_path"] = "missing.png"

    edit_frames(data, break_two)
    cameras, frames = load_cameras(data)
    with pytest.raises(WarptexError) as err:
        read_targets(cameras, frames, data)
    assert "empty.png" in str(err.value) and "nothing of this target counts" in str(err.value)


def test_render_errors_name_the_file_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["render", str(tmp_path / "missing.glb"), "--views", "2", "--resolution", "16", "--out", str(out)])
    assert_user_error(code, capsys, "missing.glb")
    code = main(["render", "default", "--cameras", str(tmp_path / "nope.json"), "--out", str(out)])
    assert_user_error(code, capsys, "nope.json")
    assert not out.exists()


def test_render_with_an_environment_file(tmp_path, capsys):
    """--env FILE lights with the file's environment; --env-intensity scales it (HDR frame, the
    procedural asset has no emission, so half the intensity is half the image)."""
    from warptex.radiance_hdr import encode_hdr

    env = np.zeros((16, 32, 3), np.float32)
    env[:8] = [1.0, 0.8, 0.6]  # a warm sky over a black floor
    (tmp_path / "sky.hdr").write_bytes(encode_hdr(env))
    renders = []
    for k in ("1", "0.5"):
        out = tmp_path / f"out{k}"
        code = main(["render", "default", "--views", "1", "--resolution", "24", "--exr", "--hdr", "--device", "cpu",
                     "--env", str(tmp_path / "sky.hdr"), "--env-intensity", k, "--out", str(out)])
        assert code == 0
        renders.append(read_image(out / "view_000.exr"))
    assert renders[0][..., :3].max() > 0.05
    np.testing.assert_allclose(renders[1][..., :3], 0.5 * renders[0][..., :3], rtol=1e-4, atol=1e-6)


# ----------------------------------------------------------------------------------------------
# optimize


def test_optimize_writes_every_output(dataset, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(optimize_argv(dataset / "transforms.json", out)) == 0
    assert "done: 6 steps" in capsys.readouterr().out
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    for v in range(VIEWS):
        for name in (f"uncertainty/uncertainty_{v:03d}.png", f"warped/warped_{v:03d}.png"):
            assert (out / name).is_file(), name
        assert Image.open(out / f"uncertainty/uncertainty_{v:03d}.png").size == (SIZE, SIZE)

    glb = load_scene(out / "optimized.glb")
    assert len(glb.triangles) == len(default_scene().triangles)
    # the GLB carries the optimized map (8-bit sRGB), not the asset's own
    textured = {m.name: m for m in glb.materials}["procedural"]
    with OpenEXR.File(str(out / "textures/base_color_0.exr")) as f:
        optimized = next(iter(f.channels().values())).pixels
    np.testing.assert_allclose(textured.base_color, optimized, atol=0.01)

    history = json.loads((out / "history.json").read_text())
    assert history["step"] == list(range(6))
    assert len(history["loss"]) == 6 and all(np.isfinite(history["loss"]))
    assert set(history["phase"]) == {"warm-up", "alignment", "refinement"}

    with np.load(out / "grids.npz") as npz:
        assert npz["grids"].shape[0] == VIEWS and npz["grids"].shape[-1] == 2
        assert npz["uncertainty"].shape == (VIEWS, SIZE, SIZE)
        assert npz["camera_shifts"].shape == (VIEWS, 2)
        assert npz["camera_zooms"].shape == (VIEWS,) and npz["camera_rolls"].shape == (VIEWS,)
        assert npz["matte_erosions"].shape == (VIEWS,)
        assert npz["colour_maps"].shape == (VIEWS, 3, 4)
        assert npz["colour_clipped_views"].shape == (VIEWS,) and npz["colour_clipped_views"].dtype == bool
    assert optimized.dtype == np.float32 and optimized.shape == (256, 256, 3)
    assert not np.array_equal(optimized, default_scene().materials[0].base_color)
    report = (out / "report.html").read_text()
    assert "convergence.png" in report and "uncertainty/uncertainty_000.png" in report


def test_interrupted_run_writes_the_last_step(dataset, tmp_path, capsys, monkeypatch):
    """Ctrl-C in the loop (a KeyboardInterrupt after step 2): the results of that step are written."""
    module = importlib.import_module("warptex.optimize")
    real = module.optimize

    def interrupt_after_step_2(*args, **kwargs):
        def callback(step, state):
            if step == 2:
                raise KeyboardInterrupt

        return real(*args, **kwargs, callback=callback)

    monkeypatch.setattr(module, "optimize", interrupt_after_step_2)
    out = tmp_path / "out"
    argv = [a for a in optimize_argv(dataset / "transforms.json", out) if a != "--quiet"]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "interrupted after 3 of 6 steps" in err and "Traceback" not in err
    # the progress bar (not --quiet) shows the phase, the rate and the loss
    assert "phase=warm-up" in err and "steps/s" in err and "loss=" in err
    for name in OUTPUTS:
        assert (out / name).is_file(), name
    assert json.loads((out / "history.json").read_text())["step"] == [0, 1, 2]
    with OpenEXR.File(str(out / "textures/base_color_0.exr")) as f:
        after = next(iter(f.channels().values())).pixels
    start = default_scene().materials[0].base_color
    assert after.shape == start.shape and not np.array_equal(after, start)


def test_same_aspect_other_size_is_resized_with_a_warning(data, tmp_path, capsys):
    image = Image.open(data.parent / "view_001.png")
    image.resize((2 * SIZE, 2 * SIZE), Image.BILINEAR).save(data.parent / "view_001.png")
    out = tmp_path / "out"
    assert main(optimize_argv(data, out, steps=2)) == 0
    err = capsys.readouterr().err
    warning = [line for line in err.splitlines() if line.startswith("warptex: warning: ")]
    assert len(warning) == 1 and "view_001.png" in warning[0] and "resized" in warning[0], err
    assert (out / "optimized.glb").is_file()


def test_non_empty_out_needs_force(dataset, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code = main(optimize_argv(dataset / "transforms.json", out, steps=2))
    assert "--force" in assert_user_error(code, capsys, out)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert main(optimize_argv(dataset / "transforms.json", out, "--force", steps=2)) == 0
    assert (out / "keep.txt").read_text() == "mine" and (out / "report.html").is_file()


def _missing_target(data):
    (data.parent / "view_001.png").unlink()
    return "view_001.png"


def _other_aspect(data):
    Image.new("RGBA", (SIZE, SIZE * 2 // 3)).save(data.parent / "view_002.png")
    return "view_002.png"


def _frame_without_target(data):
    edit_frames(data, lambda frames: frames[1].pop("file_path"))
    return "transforms.json"


def _nan_exr(data):
    pixels = np.zeros((SIZE, SIZE, 4), np.float32)
    pixels[5, 7, 1] = np.nan
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": pixels}) as f:
        f.write(str(data.parent / "nan.exr"))
    edit_frames(data, lambda frames: frames[0].update(file_path="nan.exr"))
    return "nan.exr"


def _missing_mask(data):
    edit_frames(data, lambda frames: frames[2].update(mask_path="masks/mask_002.png"))
    return "mask_002.png"


def _missing_asset(data):
    return "missing.glb"


@pytest.mark.parametrize("breakage, problem", [
    (_missing_asset, "file not found"),
    (_missing_target, "not found"),
    (_other_aspect, "aspect ratio"),
    (_frame_without_target, "3 cameras but 2 frames"),
    (_nan_exr, "NaN"),
    (_missing_mask, "mask image not found"),
])
def test_bad_inputs_fail_before_any_work(data, tmp_path, capsys, breakage, problem):
    name = breakage(data)
    argv = optimize_argv(data, tmp_path / "out")
    if name == "missing.glb":
        argv[1] = str(tmp_path / name)
    line = assert_user_error(main(argv), capsys, name)
    assert problem in line
    assert not (tmp_path / "out").exists()


def test_camera_that_sees_nothing_names_the_cameras_file(data, tmp_path, capsys):
    def look_away(frames):
        # turn camera 1 half around its own y axis: it now looks away from the asset
        m = np.asarray(frames[1]["transform_matrix"])
        m[:3, :3] = m[:3, :3] @ np.diag([-1.0, 1.0, -1.0])
        frames[1]["transform_matrix"] = m.tolist()

    edit_frames(data, look_away)
    line = assert_user_error(main(optimize_argv(data, tmp_path / "out")), capsys, "transforms.json")
    assert "see nothing" in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("extra, problem", [
    (["--device", "nosuchdevice"], "--device"),
    (["--maps", "albedo"], "--maps"),
    (["--shader", "nosuchshader"], "nosuchshader"),
    (["--env", "nosuch.hdr"], "nosuch.hdr"),
    (["--env", "transforms.json"], "transforms.json"),
])
def test_bad_options_fail_before_any_work(dataset, tmp_path, capsys, extra, problem):
    code = main(optimize_argv(dataset / "transforms.json", tmp_path / "out", *extra))
    assert problem in assert_user_error(code, capsys)
    assert not (tmp_path / "out").exists()


def test_usage_errors_exit_2(tmp_path, capsys):
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"), "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--inlier-quantile", "1"]) == 2
    assert "between 0 and 1" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--inlier-ceiling", "-1"]) == 2
    assert "--inlier-ceiling" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--gradient-blur", "-1"]) == 2
    assert "--gradient-blur" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--step-agreement", "-2"]) == 2
    assert "--step-agreement" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--untrusted-fill", "-0.1"]) == 2
    assert "--untrusted-fill" in capsys.readouterr().err
    for bad in ("0", "1.5"):  # a final fraction of the rate: (0, 1]
        assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                     "--lr-decay", bad]) == 2
        assert "--lr-decay" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--step-agreement-until", "0"]) == 2
    assert "--step-agreement-until" in capsys.readouterr().err
    assert main(["optimize", "default", "--cameras", "x.json", "--out", str(tmp_path / "o"),
                 "--colour-clipped-share", "1.5"]) == 2
    assert "--colour-clipped-share" in capsys.readouterr().err


def test_colour_clipped_share_options_parse():
    """--colour-clipped-share takes a share or none; --colour-skip-clipped (session 39) is share 0;
    neither given leaves the config's default (None here)."""
    from warptex.cli import build_parser

    def share(*extra):
        return build_parser().parse_args(["optimize", "default", "--cameras", "x.json", "--out", "o", *extra]
                                         ).colour_clipped_share

    assert share() is None
    assert share("--colour-clipped-share", "0.2") == 0.2
    assert share("--colour-clipped-share", "none") == "none"
    assert share("--colour-skip-clipped") == 0.0


# ----------------------------------------------------------------------------------------------
# starting textures, unseen texels, gutters


@pytest.fixture(scope="module")
def texels(dataset):
    """(count, seen, island) [256, 256] of the base colour of material 0: in how many views of the
    dataset each texel is covered (as the CLI's renderer, supersample 1, maps them), seen = within
    one texel of a covered one (the bilinear taps), island = texel centre inside a UV triangle."""
    from warptex.engine import Renderer

    scene = default_scene()
    cameras, _ = load_cameras(dataset / "transforms.json")
    renderer = Renderer(scene, supersample=1, device="cpu")
    count = texel_coverage(renderer, cameras, renderer.textures.layouts["base_color"], 0)
    seen = ndimage.maximum_filter(count > 0, size=3, mode="wrap")
    return count, seen, island_mask(scene, 0, *count.shape, margin=0.0)


def read_exr(path):
    with OpenEXR.File(str(path)) as f:
        return next(iter(f.channels().values())).pixels


def test_init_flat_and_backproject_start_the_run(dataset, tmp_path, texels):
    count, seen, island = texels
    truth = default_scene().materials[0].base_color
    error = {}
    for method in ("flat", "backproject"):
        out = tmp_path / method
        assert main(optimize_argv(dataset / "transforms.json", out, "--init", method, steps=2)) == 0
        before = srgb_to_linear(read_image(out / "textures/base_color_0_before.png")[..., :3])
        error[method] = np.abs(before - truth)[seen].mean()
        if method == "flat":
            np.testing.assert_allclose(before, 0.5, atol=0.003)
            # texels no view sees keep the starting value exactly, in every optimized map
            for name in ("base_color", "roughness", "metallic"):
                after = read_exr(out / f"textures/{name}_0.exr")
                assert np.all(after[island & ~seen] == 0.5), name
                assert not np.all(after[seen] == 0.5), name
    # the back-projection starts much closer to the asset's true texture where the views see it
    assert error["backproject"] < 0.6 * error["flat"], error


def test_coverage_map_unseen_texels_and_gutter(dataset, tmp_path, texels):
    count, seen, island = texels
    asset = default_scene().materials[0]
    keep, fill = tmp_path / "keep", tmp_path / "fill"
    assert main(optimize_argv(dataset / "transforms.json", keep, steps=2)) == 0
    assert main(optimize_argv(dataset / "transforms.json", fill, "--fill-unseen", steps=2)) == 0

    coverage = read_image(keep / "textures/coverage_0.png")
    assert coverage.shape[:2] == seen.shape
    np.testing.assert_array_equal(coverage[..., :3].max(-1) > 0, count > 0)  # black = no view sees the texel
    assert "textures/coverage_0.png" in (keep / "report.html").read_text()

    kept, filled = read_exr(keep / "textures/base_color_0.exr"), read_exr(fill / "textures/base_color_0.exr")
    # default: unseen island texels keep the asset's value exactly; seen ones were optimized
    np.testing.assert_array_equal(kept[island & ~seen], asset.base_color[island & ~seen])
    assert not np.array_equal(kept[seen], asset.base_color[seen])
    np.testing.assert_array_equal(read_exr(keep / "textures/roughness_0.exr")[island & ~seen],
                                  asset.roughness[island & ~seen])
    # --fill-unseen changes unseen texels only (same seed, same optimization)
    np.testing.assert_array_equal(filled[seen], kept[seen])
    changed = np.any(filled != kept, axis=-1)
    assert changed[island & ~seen].mean() > 0.5 and not changed[seen].any()

    # the gutter (outside every island, unseen) is the dilation of the islands, not the background
    gutter = ~(island | seen)
    assert gutter.mean() > 0.2
    for image in (kept, filled):
        np.testing.assert_array_equal(dilate_gutter(image, ~gutter), image)
    ring = gutter & (ndimage.convolve((~gutter).astype(int), np.ones((3, 3), int), mode="constant") > 0)
    y, x = np.nonzero(ring)
    for k in range(0, len(y), max(len(y) // 50, 1)):  # a ring texel is the mean of its island neighbours
        ys, xs = slice(max(y[k] - 1, 0), y[k] + 2), slice(max(x[k] - 1, 0), x[k] + 2)
        np.testing.assert_allclose(kept[y[k], x[k]], kept[ys, xs][~gutter[ys, xs]].mean(0), atol=1e-6)
    png = srgb_to_linear(read_image(keep / "textures/base_color_0.png")[..., :3])
    np.testing.assert_allclose(png, np.clip(kept, 0, 1), atol=0.01)
    background = asset.base_color[gutter][0]
    assert np.all(asset.base_color[gutter] == background)  # the asset's gutter is one grey
    assert np.abs(png[gutter] - background).max(-1).mean() > 0.02


def test_entry_point_help():
    exe = shutil.which("warptex")
    cmd = [exe, "--help"] if exe else [sys.executable, "-m", "warptex.cli", "--help"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    for command in ("render", "optimize", "demo", "bench"):
        assert command in done.stdout


def test_inlier_quantile_sets_both_robust_fits(dataset, tmp_path, monkeypatch):
    import importlib

    opt = importlib.import_module("warptex.optimize")  # the package exports the function under that name
    real, seen = opt.optimize, {}

    def spy(*args, **kwargs):
        seen["config"] = args[4] if len(args) > 4 else kwargs["config"]
        return real(*args, **kwargs)

    monkeypatch.setattr(opt, "optimize", spy)
    assert main(optimize_argv(dataset / "transforms.json", tmp_path / "out", "--inlier-quantile", "0.25",
                              "--reframe", "similarity", "--inlier-ceiling", "0.004", "--gradient-blur", "2.5",
                              "--step-agreement", "1.5", "--step-agreement-until", "1", "--colour-init", "identity",
                              "--untrusted-fill", "0.3", "--lr-decay", "1", "--colour-clipped-share", "none",
                              steps=1)) == 0
    assert seen["config"].inlier_quantile == 0.25 and seen["config"].colour_robust_quantile == 0.25
    assert seen["config"].reframe_silhouettes == "similarity"
    assert seen["config"].inlier_ceiling == 0.004
    assert seen["config"].texture_gradient_blur == 2.5
    assert seen["config"].texture_step_agreement == 1.5
    assert seen["config"].texture_step_agreement_until == 1.0  # to the last step, as the config allows
    assert seen["config"].colour_init == "identity"  # the default is overlap
    assert seen["config"].untrusted_fill == 0.3  # the default is 0.25
    assert seen["config"].lr_decay == 1.0  # a constant rate; the default is 0.02
    assert seen["config"].colour_clipped_share is None  # never skip; the default is 0.01
