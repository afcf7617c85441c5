"""`write_outputs` / `final_textures` from Python: unseen texels keep their start or are filled,
gutters are dilated, only optimized maps are touched, coverage maps land in the report.
One tiny run (2 views of 32 px, a 64^2 asset texture, flat start) is shared by the module."""
import os
import stat

import numpy as np
import pytest
from scipy import ndimage

from warptex.cameras import fibonacci_cameras
from warptex.config import preset
from warptex.engine import Renderer
from warptex.initialization import initial_textures
from warptex.optimize import optimize
from warptex.outputs import final_textures, write_outputs
from warptex.procedural import default_scene
from warptex.seams import fill_unseen, island_mask, texel_coverage


@pytest.fixture(scope="module")
def run():
    scene = default_scene(texture_size=64)
    center, radius = scene.bounding_sphere()
    cameras = fibonacci_cameras(center, radius, count=2, width=32, height=32)
    renderer = Renderer(scene, device="cpu")
    images = renderer.render_numpy(cameras)
    start = initial_textures(renderer, cameras, images[..., :3], images[..., 3], method="flat")
    result = optimize(renderer, cameras, images[..., :3], images[..., 3],
                      preset("multiphase", steps=2, maps=("base_color",)), textures=start)
    count = texel_coverage(renderer, cameras, start.layouts["base_color"], 0)
    seen = ndimage.maximum_filter(count > 0, size=3, mode="wrap")  # covered texels and their bilinear taps
    return scene, renderer, cameras, images, start, result, count, seen


def test_unseen_texels_keep_the_start_or_are_filled(run):
    scene, renderer, cameras, _, start, result, count, seen = run
    optimized = result.textures.image("base_color", 0).copy()
    assert 0 < seen.mean() < 1
    kept, coverage = final_textures(scene, renderer, cameras, result.textures, start, dilate_gutter=False)
    np.testing.assert_array_equal(coverage[0], count)
    after = kept.image("base_color", 0)
    np.testing.assert_array_equal(after[seen], optimized[seen])
    assert np.all(after[~seen] == 0.5)
    filled, _ = final_textures(scene, renderer, cameras, result.textures, start, dilate_gutter=False,
                               fill_unseen=True)
    np.testing.assert_array_equal(filled.image("base_color", 0), fill_unseen(optimized, seen))
    np.testing.assert_array_equal(result.textures.image("base_color", 0), optimized)  # the result is left alone


def test_write_outputs_dilates_optimized_maps_and_reports_coverage(run, tmp_path):
    scene, renderer, cameras, images, start, result, count, seen = run
    old_umask = os.umask(0o022)
    try:
        written = write_outputs(tmp_path, scene, renderer, cameras, images[..., :3], result,
                                before_textures=start, fill_unseen=True)
    finally:
        os.umask(old_umask)
    # from Python too, every file follows the umask (the report and the plots were 0600)
    modes = {p.relative_to(tmp_path).as_posix(): stat.S_IMODE(p.stat().st_mode)
             for p in tmp_path.rglob("*") if p.is_file()}
    assert {"report.html", "convergence.png", "views/after_000.png", "warped/grid_000.png"} <= set(modes)
    assert set(modes.values()) == {0o644}, modes
    island = island_mask(scene, 0, *count.shape, margin=0.0)
    gutter = ~(island | seen)
    after = written["textures"].image("base_color", 0)
    filled = fill_unseen(result.textures.image("base_color", 0), seen)
    np.testing.assert_array_equal(after[~gutter], filled[~gutter])
    assert not np.array_equal(after[gutter], filled[gutter])
    # roughness was not optimized: written exactly as the start, gutter included
    np.testing.assert_array_equal(written["textures"].image("roughness", 0), start.image("roughness", 0))
    np.testing.assert_array_equal(written["coverage"][0], count)
    assert (tmp_path / "textures/coverage_0.png").is_file()
    entry = [m for m in written["maps"] if m["after"] == "textures/coverage_0.png"]
    assert entry and entry[0]["name"] == "coverage (material 0)" and entry[0]["before"] is None
    assert "textures/coverage_0.png" in (tmp_path / "report.html").read_text()


def test_report_figures_from_one_encoding_are_the_metrics_of_the_images(rng):
    # The report encodes each image once for all its figures; they must stay metrics.psnr / ssim.
    from warptex.metrics import psnr, ssim
    from warptex.report_views import _displayed, _judge

    renders = rng.random((3, 24, 20, 4)).astype(np.float32) * 1.2 - 0.1  # some out of [0, 1]
    targets = rng.random((3, 24, 20, 3)).astype(np.float32)
    compare = rng.random((3, 24, 20)) > 0.3
    compare[1] = False  # a view with nothing to compare gets no figure and no say in the means
    per_view, fit = _judge(renders, _displayed(targets, 3), compare)
    assert per_view[1] is None
    for v in (0, 2):
        assert per_view[v] == psnr(renders[v, ..., :3], targets[v], compare[v])
    kept = [0, 2]
    assert fit["target_psnr_masked"] == psnr(renders[kept, ..., :3], targets[kept], compare[kept])
    assert fit["target_ssim_masked"] == ssim(renders[..., :3], targets, compare)


def test_report_panels_of_large_views_are_box_filtered_previews(run, tmp_path, monkeypatch):
    """Views above PANEL_MAX get panels shrunk by a whole factor (each pixel the mean of its
    block), while the captions' PSNR stays that of the full-size views."""
    from PIL import Image

    from warptex import report_views
    from warptex.plots import save_preview

    scene, renderer, cameras, images, start, result, count, seen = run
    full = write_outputs(tmp_path / "full", scene, renderer, cameras, images[..., :3], result, before_textures=start)
    monkeypatch.setattr(report_views, "PANEL_MAX", 16)
    assert report_views.preview_factor(32, 32) == 2 and report_views.preview_factor(33, 8) == 3
    small = write_outputs(tmp_path / "small", scene, renderer, cameras, images[..., :3], result, before_textures=start)
    for name in ("views/target_000.png", "views/after_001.png", "views/diff_000.png",
                 "uncertainty/uncertainty_000.png", "warped/grid_001.png", "warped/warped_000.png"):
        assert Image.open(tmp_path / "small" / name).size == (16, 16), name
        assert Image.open(tmp_path / "full" / name).size == (32, 32), name
    after = renderer.render_numpy(cameras, small["textures"])[1]
    expected = save_preview(after.reshape(16, 2, 16, 2, 4).mean(axis=(1, 3)), tmp_path / "expected.png",
                            backdrop=report_views.BACKDROP)
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "small/views/after_001.png")), expected)
    assert [v["caption"] for v in small["views"]] == [v["caption"] for v in full["views"]]


def test_final_maps_in_threads_are_the_maps_one_after_another(monkeypatch):
    """final_textures fixes each map, and texel_coverage counts each view, in threads
    (threads.in_threads): the same maps and counts as one at a time."""
    import warptex.threads as threads

    scene = default_scene(texture_size=64)
    engine = Renderer(scene, shader="lambert", device="cpu")
    cams = fibonacci_cameras([0.0, 0.0, 0.0], 2.5, 4, 64, 64)
    textures = engine.textures.copy()
    rng = np.random.default_rng(3)
    for name in textures.names():
        textures.data[name][:] = rng.random(textures.data[name].shape).astype(np.float32)
    threaded, coverage = final_textures(scene, engine, cams, textures)
    monkeypatch.setattr(threads, "in_threads", lambda work, count: [work(i) for i in range(count)])
    serial, coverage_serial = final_textures(scene, engine, cams, textures)
    for name in textures.names():
        assert np.array_equal(threaded.data[name], serial.data[name])
        assert not np.array_equal(threaded.data[name], textures.data[name])  # the gutters were filled
    assert coverage.keys() == coverage_serial.keys() and all(np.array_equal(coverage[m], coverage_serial[m]) for m in coverage)
    assert max(int(c.max()) for c in coverage.values()) >= 2  # texels seen by several views


def test_the_untrusted_fill_is_shown_where_it_acted(run, tmp_path):
    """With texels filled by --untrusted-fill, textures/untrusted_base_color_0.png shows them in
    magenta over the dimmed coverage, and the report lists it with their count."""
    from dataclasses import replace

    from warptex.imageio import read_image

    scene, renderer, cameras, images, start, result, count, seen = run
    filled = np.zeros(count.shape, bool)
    filled[10:14, 20:30] = True
    shown = replace(result, untrusted_masks={"base_color": {0: filled}})
    assert shown.untrusted_texels == {"base_color": int(filled.sum())}
    written = write_outputs(tmp_path, scene, renderer, cameras, images[..., :3], shown, before_textures=start)
    png = tmp_path / "textures/untrusted_base_color_0.png"
    image = read_image(png)[..., :3]
    np.testing.assert_allclose(image[filled], np.broadcast_to([1.0, 0.0, 1.0], image[filled].shape), atol=1 / 255)
    assert image[~filled].max() <= 0.36  # the coverage, dimmed
    entry = [m for m in written["maps"] if m["after"] == "textures/untrusted_base_color_0.png"]
    assert entry and entry[0]["name"].endswith(f": {int(filled.sum())}")
    report = (tmp_path / "report.html").read_text()
    assert "textures/untrusted_base_color_0.png" in report and "did not trust" in report
