"""The benchmark: synthetic-corruption evaluation in the paper's layout (Tables 1-3) and the
rendering gap, with timings per stage. `warptex bench` and `examples/benchmark.py` call this."""
from __future__ import annotations

import platform
import sys
import time
from dataclasses import asdict, dataclass, replace

import numpy as np
import warp as wp

from .config import preset
from .corrupt import CorruptionConfig
from .engine import TONEMAPS
from .engines import make_engine
from .errors import WarptexError
from .optimize import optimize
from .synthetic import DegradeConfig, evaluate, make_case


@dataclass
class BenchSize:
    """One workload. `quick` runs on a 2-core CPU in minutes; `paper` is the paper's workload."""

    texture: int
    views: int
    resolution: int
    steps: int
    heldout: int
    grid_size: int
    # Rates for this workload (documented settings; `paper` keeps the paper's own).
    texture_lr: float
    grid_lr: float
    uncertainty_lr: float
    lr_decay: float
    # Peak elastic misalignment of the targets in pixels; None = the corruption default (0.4% of
    # the image side, ~4 px at 1024^2). AI targets are off by a few pixels at any resolution, and
    # 0.4% of 128 px (0.5 px) would leave the grids nothing to correct.
    elastic_px: float | None = None


SIZES = {
    "quick": BenchSize(texture=128, views=12, resolution=128, steps=300, heldout=4, grid_size=16,
                       texture_lr=0.02, grid_lr=0.003, uncertainty_lr=0.03, lr_decay=0.1, elastic_px=2.5),
    "paper": BenchSize(texture=2048, views=36, resolution=1024, steps=400, heldout=8, grid_size=64,
                       texture_lr=1e-3, grid_lr=1e-4, uncertainty_lr=3e-3, lr_decay=1.0),
}
TABLE1 = ("plain", "uncertainty", "deformation", "single_phase", "multiphase")
METRIC_COLUMNS = ("train_psnr_masked", "train_ssim_masked", "train_flip_masked", "heldout_psnr_masked",
                  "heldout_ssim_masked", "texture_psnr")


def _device_name(device: str) -> str:
    d = wp.get_device(device)
    return d.name if d.is_cuda else f"CPU ({platform.processor() or platform.machine()})"


def run(case, name: str, size: BenchSize, device: str, engine=None, evaluate_in=None, targets=None,
        progress=False, with_flip=True, keep_result=False, profile=True, start=None, masks=None,
        **overrides) -> dict:
    """Optimize one preset on a case; metrics, timings and peak memory.

    engine: the engine optimized through (default the case's); evaluate_in: the engine the result
    is judged in (default the case's); targets: [V,H,W,3] (default the corrupted ones), masks
    [V,H,W] (default the corrupted ones); start: the starting Textures (default the case's
    degraded start)."""
    config = preset(name, steps=size.steps, texture_lr=size.texture_lr, grid_lr=size.grid_lr,
                    uncertainty_lr=size.uncertainty_lr, grid_size=size.grid_size, lr_decay=size.lr_decay,
                    maps=("base_color",), log_every=10, **overrides)
    engine = engine or case.renderer
    targets = case.targets if targets is None else targets
    masks = case.masks if masks is None else masks
    start = case.start_textures if start is None else start
    # Warm-up: compile every kernel and cache the G-buffer outside the timed region.
    optimize(engine, case.train, targets, masks, replace(config, steps=2), textures=start)
    is_cuda = wp.get_device(device).is_cuda
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    result = optimize(engine, case.train, targets, masks, config, textures=start,
                      progress=progress, profile=profile)
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    row = {"method": name, **evaluate(case, result.textures, renderer=evaluate_in, with_flip=with_flip)}
    V, H, W = len(case.train), case.train.height, case.train.width
    row.update(wall_s=wall, steps_per_s=config.steps / wall,
               ms_per_view_step={k: 1e3 * v / (config.steps * V) for k, v in result.timings.items()},
               pixels=V * H * W)
    if keep_result:
        row["result"] = result
    if is_cuda:
        row["peak_gpu_bytes"] = int(wp.get_mempool_used_mem_high(device))
    row["config"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()}
    return row


def make(size: BenchSize, device: str, shader="standard", tonemap="none", seed=0, asset=None, engine="warp",
         lights=None):
    """The engine (lights: its default rig when None) and a corrupted case of the bench's asset."""
    from .jobs import load_asset
    from .procedural import default_scene

    scene = default_scene(texture_size=size.texture, stand=False) if asset in (None, "default") else load_asset(asset)
    renderer = make_engine(engine, scene, shader=shader, tonemap=tonemap, device=device, lights=lights)
    case = make_case(renderer, views=size.views, resolution=size.resolution, heldout=size.heldout,
                     corruption=CorruptionConfig(seed=seed, amplitude_px=size.elastic_px),
                     degrade=DegradeConfig(maps=("base_color",)), seed=seed)
    return renderer, case


def suite_table1(size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    renderer, case = make(size, device, asset=asset, engine=engine)
    rows = [{"method": "start (degraded)", **evaluate(case, case.start_textures, with_flip=with_flip)}]
    for name in TABLE1:
        rows.append(run(case, name, size, device, progress=progress, with_flip=with_flip))
    # Clean targets with their own masks: the corrupted masks are warped with the views, and
    # since session 9 the coarse alignment follows a target's outline (85.49 -> 51.72 dB with
    # the warped masks on clean colours).
    oracle = run(case, "multiphase", size, device, targets=case.clean_train[..., :3], masks=case.clean_train[..., 3],
                 progress=progress, with_flip=with_flip)
    oracle["method"] = "multiphase, clean targets (oracle)"
    rows.append(oracle)
    return rows, case.corruption


SWEEPS = {"eps": [5e-4, 1e-3, 2e-3, 1e-2, 5e-2], "grid": [16, 32, 64, 128, 256],
          "views": [1, 2, 4, 8, 16, 32]}
"""The paper's Table 2 (eps, grid nodes per side) and Table 3 (training views) values."""


def suite_sweep(kind, size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    """One multiphase run per value of the paper's sweep. Grids with more nodes per side than the
    image has pixels are skipped (a row with a `note`): their nodes outnumber the pixels that
    drive them, so the paper's 256 only makes sense at its 1024 px. The views sweep renders a new
    case per count; its held-out cameras are the same for every count (seeded).

    The eps sweep runs on the standard shader with ACES tone mapping: without a tone map the
    engine is linear in the base colour (the only map the benchmark optimizes), so the forward
    difference is exact for every eps and the sweep measured identical results to 1e-4 dB."""
    rows = []
    tonemap = "aces" if kind == "eps" else "none"
    case = None if kind == "views" else make(size, device, tonemap=tonemap, asset=asset, engine=engine)[1]
    for value in SWEEPS[kind]:
        if kind == "views":
            sub = replace(size, views=value)
            _, c = make(sub, device, asset=asset, engine=engine)
            case = case or c
            row = run(c, "multiphase", sub, device, progress=progress, with_flip=with_flip)
        elif kind == "grid":
            side = min(case.train.width, case.train.height)
            if value > side:
                rows.append({"method": f"{kind} = {value}",
                             "note": f"skipped: {value} nodes per side > {side} px image"})
                continue
            row = run(case, "multiphase", replace(size, grid_size=value), device, progress=progress, with_flip=with_flip)
        else:
            row = run(case, "multiphase", size, device, eps=value, progress=progress, with_flip=with_flip)
        row["method"] = f"{kind} = {value}" + (" (standard + ACES)" if kind == "eps" else "")
        rows.append(row)
    return rows, case.corruption


def suite_gap(size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    """Targets from engine B (standard + ACES, the deployment engine). Textures optimized through
    engine A (lambert, no tone mapping: an external renderer) and through B, both judged in B
    against B's clean renders of the truth (the case is rendered by B, so `evaluate` uses them)."""
    renderer_b, case = make(size, device, shader="standard", tonemap="aces", asset=asset, engine=engine)
    renderer_a = make_engine(engine, renderer_b.scene, shader="lambert", tonemap="none", device=device)
    start = {"method": "start (degraded), shown in B",
             **evaluate(case, case.start_textures, renderer=renderer_b, with_flip=with_flip)}
    in_a = run(case, "multiphase", size, device, engine=renderer_a, evaluate_in=renderer_b, progress=progress,
               with_flip=with_flip)
    in_a["method"] = "optimized in A (lambert, no tone map), shown in B"
    in_b = run(case, "multiphase", size, device, engine=renderer_b, evaluate_in=renderer_b, progress=progress,
               with_flip=with_flip)
    in_b["method"] = "optimized in B (standard + ACES), shown in B"
    return [start, in_a, in_b], case.corruption


def bumpy_normal_map(size: int, cells: int = 6, depth: float = 0.35) -> np.ndarray:
    """A tangent-space normal map [size, size, 3] (0..1 as stored) of a grid of round bumps:
    height h = depth * sin(pi x)^2 sin(pi y)^2 per cell, normal (-dh/dx, -dh/dy up the image, 1)."""
    t = (np.arange(size) + 0.5) / size * cells
    x, y = np.meshgrid(t, t)
    dhdx = depth * np.pi * np.sin(2 * np.pi * x) * np.sin(np.pi * y) ** 2
    dhdy = depth * np.pi * np.sin(np.pi * x) ** 2 * np.sin(2 * np.pi * y)
    # image rows run down, tangent-space +y runs up the image
    n = np.stack([-dhdx, dhdy, np.ones_like(x)], axis=2)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return ((n + 1.0) / 2.0).astype(np.float32)


def suite_normal_maps(size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    """Targets rendered with a normal map and image-based lighting (standard shader, the studio
    environment). Base colour optimized through the same engine (normal map used) and through one
    whose asset has no normal map (what the shaders did before issue 12: the optimized colour
    must bake the bump shading in), both judged in the engine with the normal map."""
    from copy import deepcopy

    from .jobs import load_asset
    from .procedural import default_scene

    scene = default_scene(texture_size=size.texture, stand=False) if asset in (None, "default") else load_asset(asset)
    for mat in scene.materials:
        if mat.base_color is not None and mat.normal is None:
            mat.normal = bumpy_normal_map(mat.base_color.shape[0])
    scene.tangents = None
    flat = deepcopy(scene)
    for mat in flat.materials:
        mat.normal = None
    flat.tangents = None
    # lit by the engine's default, the studio (the figures in docs/results were measured so)
    renderer = make_engine(engine, scene, shader="standard", device=device)
    ignored = make_engine(engine, flat, shader="standard", device=device)
    case = make_case(renderer, views=size.views, resolution=size.resolution, heldout=size.heldout,
                     corruption=CorruptionConfig(seed=0, amplitude_px=size.elastic_px),
                     degrade=DegradeConfig(maps=("base_color",)), seed=0)
    rows = [{"method": "start (degraded)", **evaluate(case, case.start_textures, with_flip=with_flip)}]
    for label, engine in (("normal map used", renderer), ("normal map ignored", ignored)):
        row = run(case, "multiphase", size, device, engine=engine, evaluate_in=renderer, progress=progress,
                  with_flip=with_flip)
        row["method"] = f"optimized with the {label}, shown with it"
        rows.append(row)
    return rows, case.corruption


def suite_engines(size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    """The rendering gap between two real engines: the Warp engine and the OpenGL engine
    (warptex.engines), both `standard` + ACES. For each engine as the deployment engine B (its
    renders are the targets and the judge), the textures are optimized through the other engine
    and through B itself (multiphase, the Table 1 corruption). `engine` is ignored: both run.
    Both light with the same rig, the point rig (`--env none`), the lighting the suite's recorded
    figures were measured with: the gap measured is the engines', not two lightings'."""
    from .lights import default_light_rig

    rows, record = [], None
    for target_engine, other in (("opengl", "warp"), ("warp", "opengl")):
        rig = default_light_rig("none")
        renderer_b, case = make(size, device, shader="standard", tonemap="aces", asset=asset, engine=target_engine,
                                lights=rig)
        renderer_a = make_engine(other, renderer_b.scene, shader="standard", tonemap="aces", device=device,
                                 lights=rig)
        record = case.corruption
        rows.append({"method": f"start (degraded), shown in {target_engine}",
                     **evaluate(case, case.start_textures, renderer=renderer_b, with_flip=with_flip)})
        for through in (renderer_a, renderer_b):
            row = run(case, "multiphase", size, device, engine=through, evaluate_in=renderer_b, progress=progress,
                      with_flip=with_flip)
            name = other if through is renderer_a else target_engine
            row["method"] = f"optimized in {name}, shown in {target_engine}"
            rows.append(row)
    return rows, record


INIT_PRESETS = ("single_phase", "multiphase")


def suite_init(size, device, asset=None, progress=False, with_flip=True, engine="warp"):
    """What texture initialization gives `single_phase` and `multiphase` (paper Sec. 4.3: with the
    supplementary's initialization single phase matches multiphase). Each preset from the
    degraded start and from the shading-aware back-projection of the corrupted targets onto it
    (`initial_textures(..., method="backproject", start=degraded)`)."""
    from .initialization import initial_textures

    renderer, case = make(size, device, asset=asset, engine=engine)
    t0 = time.perf_counter()
    projected = initial_textures(renderer, case.train, case.targets, case.masks, method="backproject",
                                 start=case.start_textures)
    init_s = time.perf_counter() - t0
    rows = [{"method": "start (degraded)", **evaluate(case, case.start_textures, with_flip=with_flip)},
            {"method": "start (backproject)", **evaluate(case, projected, with_flip=with_flip), "wall_s": init_s}]
    for name in INIT_PRESETS:
        for label, start in (("degraded", case.start_textures), ("backproject", projected)):
            row = run(case, name, size, device, start=start, progress=progress, with_flip=with_flip)
            row["method"] = f"{name}, from {label}"
            if label == "backproject":
                row["init_s"] = init_s
            rows.append(row)
    return rows, case.corruption


def _speed_config(size: BenchSize):
    return preset("multiphase", steps=size.steps, texture_lr=size.texture_lr, grid_lr=size.grid_lr,
                  uncertainty_lr=size.uncertainty_lr, grid_size=size.grid_size, lr_decay=size.lr_decay,
                  maps=("base_color",), log_every=size.steps)


def _timed_fresh_run(renderer, cameras, targets, masks, config, start, device, progress=False):
    """(wall s, result, peak bytes or None, whether the peak is this run's alone) of one optimize
    call on a fresh engine built before the clock starts (asset loading excluded): the G-buffer
    and uv map of the cameras are computed inside the timed region. Kernels must be compiled."""
    from .profiling import peak_memory, reset_peak_memory

    fresh = type(renderer)(renderer.scene, shader=renderer.shader_name, device=device, exposure=renderer.exposure,
                     tonemap={v: k for k, v in TONEMAPS.items()}[renderer.tonemap], ldr=renderer.ldr)
    wp.synchronize_device(device)
    own_peak = reset_peak_memory(device)
    t0 = time.perf_counter()
    result = optimize(fresh, cameras, targets, masks, config, textures=start, progress=progress)
    wp.synchronize_device(device)
    return time.perf_counter() - t0, result, peak_memory(device), own_peak


def suite_speed(size, device, asset=None, progress=False, with_flip=True, repeats=3, engine="warp"):
    """Issue 6's measurement on one workload: `multiphase` wall time on a fresh engine (G-buffer
    setup included; kernel compilation and asset loading excluded by a 2-step warm-up and by
    building the engine before the clock starts), the run's peak mempool memory, the quality it
    reaches, then a second fresh run under CUDA activity timing for the stage breakdown and the
    achieved bandwidth (`report` of the first row; the CPU backend has no per-kernel timing)."""
    from .profiling import (Workload, bandwidth_table, bytes_per_step, copy_bandwidth, datasheet_bandwidth,
                            stage_times)
    from .textures import mip_layout

    renderer, case = make(size, device, asset=asset, engine=engine)
    config = _speed_config(size)
    optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2), textures=case.start_textures)
    renderer.release_caches()  # its G-buffers are not the timed run's: keep them out of its peak
    walls = []
    for _ in range(repeats):  # the median of a few fresh runs; the peak is the first run's
        wall, result, peak_run, own_run = _timed_fresh_run(renderer, case.train, case.targets, case.masks, config,
                                                           case.start_textures, device, progress)
        if not walls:
            peak, own_peak = peak_run, own_run
        walls.append(wall)
        result._device_state = None  # the next run's peak must not include this one's buffers
    wall = float(np.median(walls))
    V, H, W = len(case.train), case.train.height, case.train.width
    row = {"method": f"multiphase, fresh engine (G-buffer setup timed), median of {repeats}",
           **evaluate(case, result.textures, with_flip=with_flip),
           "wall_s": wall, "wall_runs_s": walls, "steps_per_s": config.steps / wall, "pixels": V * H * W}
    if peak is not None:
        row["peak_gpu_bytes"] = peak
        row["peak_is_this_run"] = own_peak

    holder = {}

    def profiled():
        holder["wall"] = _timed_fresh_run(renderer, case.train, case.targets, case.masks, config,
                                          case.start_textures, device)[0]

    _, stage_ms, activities = stage_times(profiled, device)
    material = renderer.uv_map(case.train).material.numpy()
    covered = material >= 0
    layouts = case.start_textures.layouts
    workload = Workload(pixels=V * H * W, covered=int(covered.sum()),
                        weighted=int((covered & (case.masks.reshape(-1) > 0)).sum()),
                        map_floats=layouts["base_color"].size, mip_floats=mip_layout(layouts["base_color"]).size,
                        sampled_floats=sum(layouts[n].size for n in layouts if layouts[n].size))
    texture_steps = sum(p.stop - p.start for p in config.phases() if p.texture)
    row["stage_gpu_ms"] = stage_ms
    row["texture_steps"] = texture_steps
    row["activities"] = sorted(([k, n, ms] for k, (n, ms) in activities.items()), key=lambda r: -r[2])
    if stage_ms:
        peak_bw = datasheet_bandwidth(device)
        copy_rate = copy_bandwidth(device)
        row["datasheet_bandwidth"] = peak_bw
        row["copy_bandwidth"] = copy_rate
        per_stage = {k: v for k, v in stage_ms.items() if k != "grid"}
        table = bandwidth_table(per_stage, texture_steps, bytes_per_step(workload), peak_bw, copy_rate)
        ref = f"datasheet {peak_bw / 1e12:.2f} TB/s" if peak_bw else "no datasheet figure"
        row["report"] = (f"Stage breakdown of a second fresh run ({holder['wall']:.2f} s under CUDA activity "
                         f"timing; GPU ms per texture step, {texture_steps} of {config.steps} steps; grid "
                         f"{stage_ms.get('grid', 0.0):.1f} ms in all; setup = rasterization, uploads, checks):\n\n"
                         f"{table}\n\nCard: {_device_name(device)}, {ref}, measured copy "
                         f"{copy_rate / 1e12:.2f} TB/s; {workload.covered / workload.pixels:.0%} of pixels covered.")
    return [row], case.corruption


def scaling_cases(size: BenchSize) -> list[tuple[int, int, int]]:
    """(texture, views, image) cases around a workload: views x1/4..x2, image x1/2..x2, texture
    x1/2..x2, and the largest texture with the most views (4096^2 x 72 for `paper`)."""
    t, v, r = size.texture, size.views, size.resolution
    cases = [(t, max(1, v // 4), r), (t, max(1, v // 2), r), (t, v, r), (t, 2 * v, r),
             (t, v, max(16, r // 2)), (t, v, 2 * r), (max(48, t // 2), v, r), (2 * t, v, r), (2 * t, 2 * v, r)]
    return list(dict.fromkeys(cases))


def suite_scaling(size, device, asset=None, progress=False, with_flip=True, cases=None, engine="warp"):
    """Wall time of `multiphase` against views, image size and texture size (fresh engine per
    case, clean renders as targets: the loop's cost does not depend on their content), with each
    run's peak mempool memory. Rows carry texture / views / image; `with_flip` is unused."""
    from .cameras import fibonacci_cameras
    from .procedural import default_scene

    rows = []
    scenes = {}
    config = _speed_config(size)
    for tex, views, res in cases or scaling_cases(size):
        if tex not in scenes:
            scenes[tex] = default_scene(texture_size=tex, stand=False)
        renderer = make_engine(engine, scenes[tex], device=device)
        c, radius = scenes[tex].bounding_sphere()
        cams = fibonacci_cameras(c, radius, views, res, res)
        targets = renderer.render_numpy(cams)
        # The RGBA render as the targets (alpha = coverage is the mask), uploaded as it is.
        optimize(renderer, cams, targets, None, replace(config, steps=2))
        renderer.release_caches()
        wall, result, peak, own = _timed_fresh_run(renderer, cams, targets, None, config, None, device, progress)
        # The result's device buffers (uncertainty, warped targets) must not count in the next
        # case's peak (they did in the first recorded run: docs/results/session2/final).
        del targets, result
        row = {"method": f"{tex}^2 texture, {views} x {res}^2", "texture": tex, "views": views, "image": res,
               "wall_s": wall, "steps_per_s": config.steps / wall, "ms_per_step": 1e3 * wall / config.steps}
        if peak is not None:
            row["peak_gpu_bytes"] = peak
            row["peak_is_this_run"] = own
        rows.append(row)
    return rows, {}


def scaling_table(rows) -> str:
    lines = ["| texture | views | image | wall s | ms per step | peak GPU MiB |", "|---|---|---|---|---|---|"]
    for r in rows:
        peak = r.get("peak_gpu_bytes")
        lines.append(f"| {r['texture']}^2 | {r['views']} | {r['image']}^2 | {r['wall_s']:.2f} | "
                     f"{r['ms_per_step']:.2f} | {peak / 2**20:.0f} |" if peak else
                     f"| {r['texture']}^2 | {r['views']} | {r['image']}^2 | {r['wall_s']:.2f} | "
                     f"{r['ms_per_step']:.2f} | – |")
    return "\n".join(lines)


SUITES = ("table1", "eps", "grid", "views", "gap", "init", "engines", "normal_maps")
"""What `--suite all` runs, in this order."""
TIMING_SUITES = ("speed", "scaling")
"""Speed suites (issue 6), run on their own: `--suite speed`, `--suite scaling`."""


def markdown_table(rows, columns=METRIC_COLUMNS) -> str:
    head = ["method", *columns, "wall s", "steps/s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r["method"]) + (f" ({r['note']})" if r.get("note") else "")]
        for c in columns:
            v = r.get(c)
            cells.append("–" if v is None else (f"{v:.2f}" if "psnr" in c else f"{v:.3f}"))
        cells.append(f"{r['wall_s']:.1f}" if "wall_s" in r else "–")
        cells.append(f"{r['steps_per_s']:.1f}" if "steps_per_s" in r else "–")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def stage_table(rows) -> str:
    stages = ("render", "loss", "grid", "scatter", "adam")
    lines = ["| method | " + " | ".join(f"{s} ms/view-step" for s in stages) + " | peak GPU MiB |",
             "|" + "---|" * (len(stages) + 2)]
    for r in rows:
        if "ms_per_view_step" not in r:
            continue
        t = r["ms_per_view_step"]
        peak = r.get("peak_gpu_bytes")
        cells = [str(r["method"]), *(f"{t.get(s, 0.0):.3f}" for s in stages),
                 f"{peak / 2**20:.0f}" if peak else "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _suite_engine(suite: str, engine: str) -> str:
    """The engine(s) a suite ran on: `engines` runs both, the others `--engine`."""
    return {"engines": "warp and opengl"}.get(suite, engine)


def bench_main(args) -> None:
    from .device import resolve_device
    from .jobs import write_json

    device = resolve_device(args.device)
    from .bench_quality import QUALITY_SUITES, quality_main

    if all(x in QUALITY_SUITES + ("quality",) for x in args.suite.split(",")):
        if (getattr(args, "engine", None) or "warp") != "warp":
            # not silently on the Warp engine: the quality suites build their own Warp renderers
            raise WarptexError(f"--engine {args.engine}: the quality suites ({args.suite}) run on the Warp engine only")
        return quality_main(args, device, _device_name(device))
    if getattr(args, "colour_init", None):
        raise WarptexError(f"--colour-init is for the quality suites ({', '.join(QUALITY_SUITES)}), not {args.suite}")
    if args.size not in SIZES:
        raise WarptexError(f"size {args.size!r} is for the quality suites ({', '.join(QUALITY_SUITES)}); "
                         f"choose {', '.join(SIZES)}")
    size = SIZES[args.size]
    if getattr(args, "steps", None):
        size = replace(size, steps=args.steps)
    if getattr(args, "views", None):
        size = replace(size, views=args.views)
    suites = SUITES if args.suite == "all" else (args.suite,)
    unknown = [x for x in suites if x not in SUITES + TIMING_SUITES]
    if unknown:
        raise WarptexError(f"unknown suite {unknown[0]!r}; choose {', '.join(SUITES + TIMING_SUITES)} or all")
    assets = getattr(args, "assets", None) or [None]
    progress = not getattr(args, "quiet", False)
    engine = getattr(args, "engine", None) or "warp"
    out = {"device": _device_name(device), "engine": engine, "size": args.size, "workload": asdict(size),
           "suites": {}}
    if engine == "opengl" or "engines" in suites:
        from .engines.opengl.context import renderer_info

        out["opengl"] = renderer_info()
        # Said at once: a run cut short by a time limit still tells which driver rendered.
        print(f"OpenGL renderer: {out['opengl']}", file=sys.stderr, flush=True)
    for asset in assets:
        for suite in suites:
            t0 = time.perf_counter()
            if suite == "table1":
                rows, record = suite_table1(size, device, asset, progress=progress, engine=engine)
            elif suite == "gap":
                rows, record = suite_gap(size, device, asset, progress=progress, engine=engine)
            elif suite == "init":
                rows, record = suite_init(size, device, asset, progress=progress, engine=engine)
            elif suite == "normal_maps":
                rows, record = suite_normal_maps(size, device, asset, progress=progress, engine=engine)
            elif suite == "speed":
                rows, record = suite_speed(size, device, asset, progress=progress, engine=engine)
            elif suite == "scaling":
                rows, record = suite_scaling(size, device, asset, progress=progress, engine=engine)
            elif suite == "engines":
                rows, record = suite_engines(size, device, asset, progress=progress)
            else:
                rows, record = suite_sweep(suite, size, device, asset, progress=progress, engine=engine)
            name = f"{suite}:{asset or 'default'}"
            out["suites"][name] = {"rows": rows, "corruption": record, "seconds": time.perf_counter() - t0}
            print(f"\n## {suite} — {asset or 'bundled procedural asset'} — {args.size} — {out['device']}"
                  f" — engine {_suite_engine(suite, engine)}"
                  f"{' (OpenGL: ' + out['opengl'] + ')' if 'opengl' in out else ''}\n")
            if suite == "scaling":
                print(scaling_table(rows))
            else:
                print(markdown_table(rows))
                print()
                print(stage_table(rows))
            for row in rows:
                if row.get("peak_gpu_bytes"):
                    scope = "this run" if row.get("peak_is_this_run") else "the process so far"
                    print(f"peak GPU memory ({scope}), {row['method']}: {row['peak_gpu_bytes'] / 2**30:.2f} GiB")
                if row.get("report"):
                    print()
                    print(row["report"])
            write_json(args.out, _jsonable(out))
    print(f"\nwrote {args.out}")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


__all__ = ["SIZES", "SUITES", "TIMING_SUITES", "SWEEPS", "BenchSize", "run", "make", "suite_table1", "suite_sweep",
           "suite_gap", "suite_engines", "suite_init", "suite_normal_maps", "suite_speed", "suite_scaling",
           "scaling_cases", "markdown_table", "bumpy_normal_map",
           "stage_table", "scaling_table", "bench_main"]
