"""Smoke runs of the benchmark suites on a tiny workload (CPU backend, seconds): every row carries
the metrics, PSNRs are finite, the tables print and `bench_main` writes valid JSON."""
import argparse
import json
import math

import numpy as np
import pytest
import warp as wp

from warptex import bench
from warptex.engine import Renderer
from warptex.synthetic import evaluate

# 48: the smallest texture the procedural asset supports (warptex/procedural.py).
TINY = bench.BenchSize(texture=48, views=3, resolution=48, steps=4, heldout=1, grid_size=4,
                       texture_lr=0.005, grid_lr=0.003, uncertainty_lr=0.03, lr_decay=0.1)
METRICS = ("train_psnr_masked", "train_ssim_masked", "heldout_psnr_masked", "heldout_ssim_masked", "texture_psnr")


def check_rows(rows, optimized):
    for row in rows:
        for key in METRICS:
            assert key in row, (row["method"], key)
        for key in ("train_psnr_masked", "heldout_psnr_masked", "texture_psnr"):
            assert math.isfinite(row[key]), (row["method"], key, row[key])
    runs = [r for r in rows if "steps_per_s" in r]
    assert len(runs) == optimized
    for row in runs:
        assert row["wall_s"] > 0 and row["config"]["steps"] == TINY.steps
        assert set(row["ms_per_view_step"]) >= {"render", "loss", "scatter", "adam"}


def test_table1_rows_and_tables(device):
    rows, record = bench.suite_table1(TINY, device, with_flip=False)
    assert [r["method"] for r in rows] == ["start (degraded)", *bench.TABLE1, "multiphase, clean targets (oracle)"]
    check_rows(rows, optimized=len(bench.TABLE1) + 1)
    table = bench.markdown_table(rows)
    assert table.count("\n") == len(rows) + 1 and "multiphase" in table
    assert bench.stage_table(rows).count("\n") == len(rows)  # the start row has no timings
    assert isinstance(record, dict)


def test_gap_evaluates_in_b_against_b(device):
    rows, _ = bench.suite_gap(TINY, device, with_flip=False)
    assert len(rows) == 3 and "A (lambert" in rows[1]["method"] and "B (standard + ACES)" in rows[2]["method"]
    check_rows(rows, optimized=2)
    # The references are B's clean renders: a second engine configured like B re-renders them and
    # scores the same; the lambert engine A does not (different references).
    renderer_b, case = bench.make(TINY, device, shader="standard", tonemap="aces")
    same_b = Renderer(renderer_b.scene, shader="standard", tonemap="aces", device=device)
    a = Renderer(renderer_b.scene, shader="lambert", tonemap="none", device=device)
    np.testing.assert_allclose(same_b.render_numpy(case.train, case.true_textures), case.clean_train, atol=1e-5)
    in_case = evaluate(case, case.start_textures, with_flip=False)
    in_same = evaluate(case, case.start_textures, renderer=same_b, with_flip=False)
    in_a = evaluate(case, case.start_textures, renderer=a, with_flip=False)
    assert in_same["train_psnr_masked"] == pytest.approx(in_case["train_psnr_masked"], abs=1e-3)
    assert abs(in_a["train_psnr_masked"] - in_case["train_psnr_masked"]) > 1e-2


def test_grid_sweep_skips_grids_finer_than_the_image(device, monkeypatch):
    monkeypatch.setitem(bench.SWEEPS, "grid", [16, 64])
    rows, _ = bench.suite_sweep("grid", TINY, device, with_flip=False)
    assert rows[0]["method"] == "grid = 16" and rows[0]["config"]["grid_size"] == 16
    assert "skipped" in rows[1]["note"] and "train_psnr_masked" not in rows[1]
    assert "skipped" in bench.markdown_table(rows)


def test_bench_main_writes_valid_json(device, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(bench.SIZES, "tiny", TINY)
    out = tmp_path / "results.json"
    args = argparse.Namespace(assets=[], suite="init", size="tiny", device=device, steps=None, out=str(out),
                              quiet=True)
    bench.bench_main(args)
    data = json.loads(out.read_text())
    suite = data["suites"]["init:default"]
    methods = [r["method"] for r in suite["rows"]]
    assert methods[:2] == ["start (degraded)", "start (backproject)"]
    assert {"single_phase, from backproject", "multiphase, from degraded"} <= set(methods)
    assert data["workload"]["steps"] == TINY.steps and suite["seconds"] > 0
    for row in suite["rows"]:
        assert math.isfinite(row["train_psnr_masked"])
    assert "## init" in capsys.readouterr().out
    with pytest.raises(ValueError, match="unknown suite"):
        bench.bench_main(argparse.Namespace(**{**vars(args), "suite": "nope"}))


def test_speed_suite_times_a_fresh_engine(device):
    rows, _ = bench.suite_speed(TINY, device, with_flip=False)
    (row,) = rows
    assert row["wall_s"] > 0 and row["steps_per_s"] > 0 and 0 < row["texture_steps"] <= TINY.steps
    assert math.isfinite(row["train_psnr_masked"])
    if device == "cpu":  # no per-kernel CUDA timing on the CPU backend
        assert row["stage_gpu_ms"] == {} and "report" not in row


def test_scaling_suite_rows(device):
    cases = [(48, 2, 32), (48, 3, 32)]
    rows, _ = bench.suite_scaling(TINY, device, cases=cases)
    assert [(r["texture"], r["views"], r["image"]) for r in rows] == cases
    assert all(r["wall_s"] > 0 for r in rows)
    table = bench.scaling_table(rows)
    assert table.count("\n") == len(rows) + 1
    assert bench.scaling_cases(bench.SIZES["paper"])[-1] == (4096, 72, 1024)


def test_stage_names_and_byte_model():
    from warptex import profiling

    assert profiling.stage_of("forward kernel make_shade_kernel__locals__shade_eefa03a5") == "render"
    assert profiling.stage_of("forward kernel perturbation_mip_level_2ec1") == "scatter"
    for kernel in ("scatter_footprints_eb8c", "accumulate_down_977b", "gather_gradient_accumulated_8e72"):
        assert profiling.stage_of(f"forward kernel {kernel}") == "scatter"
    # Every kernel of the optimizer's step has a stage; only the one-off setup ones fall to "setup".
    import warptex.kernels.colour as C
    import warptex.kernels.deformation as D
    import warptex.kernels.footprint as F
    import warptex.kernels.perturb as PT
    import warptex.kernels.pyramid as PY
    import warptex.kernels.sampled as SA
    import warptex.kernels.scatter as S
    for module in (F, S, SA, PT, D, C, PY):
        for name in dir(module):
            obj = getattr(module, name)
            if isinstance(obj, wp.Kernel) and name not in ("footprint_count", "footprint_fill", "footprint_lod"):
                assert profiling.stage_of(f"forward kernel {obj.key}_abc") != "setup", name
    assert profiling.stage_of("forward kernel perturb_a330") == "perturb"
    assert profiling.stage_of("forward kernel pixel_loss_update_1") == "loss"
    assert profiling.stage_of("memcpy HtoD") == "setup"
    w = profiling.Workload(pixels=1000, covered=400, weighted=300, map_floats=300, mip_floats=400, sampled_floats=500)
    model = profiling.bytes_per_step(w)
    assert set(model) == {"render", "loss", "scatter", "perturb", "adam"} and all(v > 0 for v in model.values())
    table = profiling.bandwidth_table({"render": 2.0, "loss": 1.0, "setup": 3.0}, 10, model, 1e12, None)
    assert "| render |" in table and "| setup |" in table and table.splitlines()[-1].startswith("| all | 0.600")


@pytest.mark.parametrize("engine", ["warp", "opengl"])
def test_normal_maps_suite_judges_both_in_the_normal_mapped_engine(device, engine):
    rows, _ = bench.suite_normal_maps(TINY, device, with_flip=False, engine=engine)
    assert [r["method"] for r in rows] == ["start (degraded)", "optimized with the normal map used, shown with it",
                                           "optimized with the normal map ignored, shown with it"]
    check_rows(rows, optimized=2)
    n = bench.bumpy_normal_map(32) * 2 - 1
    np.testing.assert_allclose(np.linalg.norm(n, axis=2), 1.0, atol=1e-6)
    assert n[..., 2].min() < 0.9  # it has slopes to shade
