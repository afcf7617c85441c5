"""The per-view panels of a run's report and what the page says about the run: previews on one
backdrop, |after - target| differences and uncertainty heatmaps on shared scales (with their
colour-bar legends), deformation grids, per-view PSNR and the run's settings."""
from __future__ import annotations

import datetime
import os
import platform
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# The brightest difference shown: 64 of 255 8-bit levels, one scale for every view and run.
DIFFERENCE_MAX = 64.0 / 255.0
UNCERTAINTY_CMAP = "magma"
DIFFERENCE_CMAP = "viridis"
BACKDROP = "gray"  # every photographic panel (targets and renders) over the same middle gray
# The longest side of a view's panels. Larger views are box-filtered down by a whole factor: at
# 36 x 1024^2 the full-size panels (eight PNGs a view) took longer to write than the GPU took to
# optimize, and a page of 36 views shows each panel a few hundred pixels wide anyway. The PSNR
# captions and fit figures are still measured on the full-size views.
PANEL_MAX = 512


def preview_factor(height: int, width: int) -> int:
    """The whole factor that brings a view's longer side to at most PANEL_MAX pixels."""
    return max(1, -(-max(int(height), int(width)) // PANEL_MAX))


def _shrink(x: np.ndarray, f: int) -> np.ndarray:
    """Mean over f x f blocks of [H,W,...] (edges padded by repetition); f = 1 returns x."""
    if f == 1:
        return x
    x = np.asarray(x, np.float32)
    pad = ((0, (-x.shape[0]) % f), (0, (-x.shape[1]) % f)) + ((0, 0),) * (x.ndim - 2)
    if pad[0][1] or pad[1][1]:
        x = np.pad(x, pad, mode="edge")
    h, w = x.shape[0] // f, x.shape[1] // f
    return x.reshape(h, f, w, f, *x.shape[2:]).mean(axis=(1, 3))


@dataclass
class ReportRun:
    """One optimization shown in the report: its name, the maps rendered as its "after" and the
    `OptimizeResult` (uncertainty, grids, warped targets, config, history)."""

    label: str
    textures: object
    result: object
    seconds: float | None = None
    """Wall time of the optimization; None = the time of its last logged step."""


def _tag(v: int) -> str:
    return f"{v:03d}"


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in label).strip("_") or "run"


def _uses(result, what: str) -> bool:
    config = getattr(result, "config", None)
    return bool(getattr(config, what, True)) if config is not None else True


def _displayed(images, views: int) -> list[np.ndarray]:
    """Each view's RGB as a display shows it (clipped to [0, 1], sRGB, float64: what `metrics`
    compares), the views in threads. The report encodes the targets once and each render once
    for all its figures: encoding 36 x 1024^2 views again for every figure cost a paper-size job
    more than its optimization."""
    from .metrics import linear_to_srgb
    from .threads import in_threads

    return in_threads(lambda v: linear_to_srgb(np.asarray(images[v])[..., :3]).astype(np.float64), views)


def _judge(renders, targets_shown, compare) -> tuple[list, dict]:
    """Each view's PSNR against its target on the object pixels `compare` [V,H,W] bool (None
    where it selects none), and the mean over views of PSNR / SSIM there: how closely the
    renders fit targets that may be wrong (with a clean reference, the bench's metrics say more).
    The figures are `metrics.psnr` / `metrics.ssim` of the same images, computed from one
    encoding."""
    from .metrics import _mean_over_views, _psnr_of, _ssim_maps, _ssim_of_maps
    from .threads import in_threads

    V = len(compare)
    shown = _displayed(renders, V)
    per_view = in_threads(lambda v: _psnr_of(shown[v][None], targets_shown[v][None], compare[v][None], 1.0)
                         if compare[v].any() else None, V)
    fit = {"target_psnr_masked": float(_mean_over_views([x for x in per_view if x is not None], "psnr")),
           "target_ssim_masked": float(_ssim_of_maps(_ssim_maps(shown, targets_shown, 1.0), compare))}
    return [None if x is None else float(x) for x in per_view], fit


def _uncertainty_range(runs, masks) -> tuple[float, float] | None:
    """One colour range (1st / 99th percentile of the object pixels) over every run that learns
    uncertainty, so that the heat maps of all views and presets compare."""
    lows, highs = [], []
    for run in runs:
        if not _uses(run.result, "use_uncertainty"):
            continue
        s = np.asarray(run.result.uncertainty, np.float32)
        vals = s[(masks > 0) & np.isfinite(s)]
        if vals.size:
            lo, hi = np.percentile(vals, [1.0, 99.0])
            lows.append(float(lo))
            highs.append(float(hi))
    if not lows:
        return None
    lo, hi = min(lows), max(highs)
    return (lo, hi) if hi > lo else (lo - 0.5, lo + 0.5)


def _sigma_ticks(lo: float, hi: float) -> list[tuple[float, str]]:
    """Tick positions in s = log sigma^2 labelled with sigma = exp(s / 2)."""
    return [(s, f"s={s:.1f} (σ={np.exp(0.5 * s):.2g})") for s in np.linspace(lo, hi, 3)]


def write_view_panels(out, renderer, cameras, targets, masks, runs, before_textures, references=None) -> dict:
    """Write the report's images of every view under `out` and return what `write_report` needs.

    targets: [V,H,W,3] linear, premultiplied by masks [V,H,W]; references: [V,H,W,4] clean
    renders of the true textures when they are known (synthetic data), else None.
    runs: [ReportRun] in display order, the last is the run whose maps are written; each is
    rendered once.
    Panels of views larger than PANEL_MAX are box-filtered down (`preview_factor`); the captions'
    and `fit`'s figures are of the full-size views.
    Files: views/target_, reference_, before_ (PNG previews), views/after_<run>_, diff_<run>_,
    refdiff_<run>_, warped/warped_<run>_, warped/grid_<run>_, uncertainty/uncertainty_<run>_
    (the last run's files without the <run>_ part).

    Returns {"views": [...], "legends": [...], "fit": {run label: {metric: value}}} where each view
    is {"name", "caption", "rows": [{"label", "panels": [{"kind", "src" | "note"}]}]}.
    """
    from .threads import in_threads
    from .plots import deformation_grid_image, difference_image, save_preview, uncertainty_heatmap

    out = Path(out)
    for sub in ("views", "uncertainty", "warped"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    V = len(cameras)
    masks = np.asarray(masks, np.float32) if masks is not None else np.ones(targets.shape[:3], np.float32)
    target_rgba = np.concatenate([targets[..., :3], masks[..., None]], axis=-1)
    before = renderer.render_numpy(cameras, before_textures)
    coverage = before[..., 3]
    # The comparisons count object pixels the target also covers.
    compare = (coverage > 0.5) & (masks > 0.5)
    s_range = _uncertainty_range(runs, coverage)

    views = [{"name": f"view {v}", "rows": [{"label": "inputs", "panels": []}], "psnr": {}} for v in range(V)]
    targets_shown = _displayed(targets, V)
    before_psnr, start_fit = _judge(before, targets_shown, compare)
    fit = {"start": {}}
    f = preview_factor(cameras.height, cameras.width)
    small_targets = [_shrink(targets[v], f) for v in range(V)]  # each view's panels shrink alike
    small_compare = [_shrink(compare[v], f) > 0.5 for v in range(V)]

    def inputs(v):
        tag = _tag(v)
        panels = views[v]["rows"][0]["panels"]
        save_preview(_shrink(target_rgba[v], f), out / "views" / f"target_{tag}.png", backdrop=BACKDROP)
        panels.append({"kind": "target", "src": f"views/target_{tag}.png"})
        if references is not None:
            save_preview(_shrink(references[v], f), out / "views" / f"reference_{tag}.png", backdrop=BACKDROP)
            panels.append({"kind": "reference", "src": f"views/reference_{tag}.png"})
        small_before = _shrink(before[v], f)
        save_preview(small_before, out / "views" / f"before_{tag}.png", backdrop=BACKDROP)
        panels.append({"kind": "before", "src": f"views/before_{tag}.png"})
        difference_image(small_before, small_targets[v], out / "views" / f"diff_before_{tag}.png",
                         mask=small_compare[v], vmax=DIFFERENCE_MAX, cmap=DIFFERENCE_CMAP)
        panels.append({"kind": "before_difference", "src": f"views/diff_before_{tag}.png"})
        views[v]["psnr"]["before"] = before_psnr[v]

    in_threads(inputs, V)
    fit["start"].update(start_fit)

    for k, run in enumerate(runs):
        stem = "" if k == len(runs) - 1 else f"{_slug(run.label)}_"
        result = run.result
        after = renderer.render_numpy(cameras, run.textures)
        after_psnr, fit[run.label] = _judge(after, targets_shown, compare)
        uses_u, uses_g = _uses(result, "use_uncertainty"), _uses(result, "use_deformation")
        uncertainty = np.asarray(result.uncertainty) if uses_u else None
        grids = np.asarray(result.grids) if uses_g else None
        warped = np.asarray(result.warped_targets) if uses_g else None

        def outputs(v):
            tag = f"{stem}{_tag(v)}"
            panels = []
            small_warped = None
            if warped is not None:
                small_warped = _shrink(np.concatenate([warped[v][..., :3], masks[v][..., None]], axis=-1), f)
                save_preview(small_warped, out / "warped" / f"warped_{tag}.png", backdrop=BACKDROP)
                panels.append({"kind": "warped", "src": f"warped/warped_{tag}.png"})
            else:
                panels.append({"kind": "warped", "note": f"{run.label} learns no deformation grids"})
            small_after = _shrink(after[v], f)
            save_preview(small_after, out / "views" / f"after_{tag}.png", backdrop=BACKDROP)
            panels.append({"kind": "after", "src": f"views/after_{tag}.png"})
            difference_image(small_after, small_targets[v], out / "views" / f"diff_{tag}.png",
                             mask=small_compare[v], vmax=DIFFERENCE_MAX, cmap=DIFFERENCE_CMAP)
            panels.append({"kind": "difference", "src": f"views/diff_{tag}.png"})
            if references is not None:
                small_reference = _shrink(references[v], f)
                difference_image(small_after, small_reference, out / "views" / f"refdiff_{tag}.png",
                                 mask=small_reference[..., 3] > 0.5, vmax=DIFFERENCE_MAX, cmap=DIFFERENCE_CMAP)
                panels.append({"kind": "reference_difference", "src": f"views/refdiff_{tag}.png"})
            if uncertainty is not None:
                lo, hi = s_range
                s_view, s_mask = uncertainty[v], coverage[v] > 0
                if f > 1:  # a non-finite s would spread over its block: the mask paints it
                    finite = np.isfinite(s_view)
                    s_view = _shrink(np.where(finite, s_view, 0.0), f)
                    s_mask = _shrink(s_mask & finite, f) > 0.5
                uncertainty_heatmap(s_view, out / "uncertainty" / f"uncertainty_{tag}.png",
                                    mask=s_mask, vmin=lo, vmax=hi, cmap=UNCERTAINTY_CMAP)
                panels.append({"kind": "uncertainty", "src": f"uncertainty/uncertainty_{tag}.png"})
            else:
                panels.append({"kind": "uncertainty", "note": f"{run.label} learns no uncertainty maps"})
            if grids is not None:
                # Offsets are in the view's pixels: divided by f they are in the panel's.
                deformation_grid_image(grids[v] / f, -(-cameras.height // f), -(-cameras.width // f),
                                       out / "warped" / f"grid_{tag}.png", background=small_warped[..., :3])
                panels.append({"kind": "grid", "src": f"warped/grid_{tag}.png"})
            else:
                panels.append({"kind": "grid", "note": f"{run.label} learns no deformation grids"})
            views[v]["psnr"][run.label] = after_psnr[v]
            return {"label": run.label, "panels": panels}

        for v, row in enumerate(in_threads(outputs, V)):
            views[v]["rows"].append(row)
        del after

    for view in views:
        parts = [f"{name} {value:.2f} dB" for name, value in view.pop("psnr").items() if value is not None]
        view["caption"] = ("PSNR against the target, object pixels: " + ", ".join(parts)) if parts else ""

    legends = [{
        "title": "|render − target| (difference panels)",
        "cmap": DIFFERENCE_CMAP, "lo": 0.0, "hi": DIFFERENCE_MAX * 255.0,
        "ticks": [(0.0, "0"), (32.0, "32"), (64.0, "≥ 64 of 255 levels")],
        "text": "Mean absolute difference over R, G and B as displayed (sRGB, 8-bit levels), on object "
                "pixels the target covers; one scale for every view and run. Dark gray: not compared.",
    }]
    if s_range is not None:
        legends.append({
            "title": "uncertainty s = log σ² (uncertainty panels)",
            "cmap": UNCERTAINTY_CMAP, "lo": s_range[0], "hi": s_range[1], "ticks": _sigma_ticks(*s_range),
            "text": "The per-pixel log-variance the robust loss learned: a pixel's error counts 1 / (2σ²), "
                    "so bright pixels (large σ, in linear colour units) are the ones the optimizer stopped "
                    "trusting — hallucinated content, misaligned edges; dark ones are trusted. One scale for "
                    "every view and run (1st to 99th percentile). Dark gray: background.",
        })
    return {"views": views, "legends": legends, "fit": fit}


def describe_device(device: str) -> str:
    """A device string as people name it: the GPU's name, or the CPU and its core count."""
    import warp as wp

    d = wp.get_device(device)
    if d.is_cuda:
        return f"{d.name} ({device})"
    cpu = platform.processor() or platform.machine()
    return f"CPU {cpu}, {os.cpu_count()} cores (Warp's CPU backend)"


def _map_sizes(textures) -> str:
    parts = []
    for name in textures.names():
        lay = textures.layouts[name]
        sizes = sorted({f"{lay.widths[m]}x{lay.heights[m]}" for m in range(len(lay.offsets)) if lay.has(m)})
        parts.append(f"{name} {', '.join(sizes)}")
    return "; ".join(parts)


COLOUR_CORRECTED = 0.02
"""A view's colour map counts as a correction in the report when an entry of [A | c] is this far
from the identity's."""


def _colour_maps_row(result, config) -> str | None:
    """The "Colour maps" row: how many views the per-view colour maps corrected, and which ones
    the fits left their clipped pixels out of (OptimizeConfig.colour_clipped_share)."""
    maps = getattr(result, "colour_transforms", None)
    if not getattr(config, "colour_correction", False) or maps is None:
        return None
    off = np.abs(np.asarray(maps, np.float64) - np.eye(3, 4)).reshape(len(maps), -1).max(1)
    text = (f"{int((off > COLOUR_CORRECTED).sum())} of {len(maps)} views corrected by more than "
            f"{COLOUR_CORRECTED:g} (largest {off.max():.2f})")
    clipped = getattr(result, "colour_clipped_views", None)
    if clipped is not None and np.any(clipped):
        views = [str(v) for v in np.flatnonzero(clipped)]
        text += "; fitted without their clipped pixels (a colour cast clipped them): view" + (
            "s " if len(views) > 1 else " ") + ", ".join(views[:16]) + (" ..." if len(views) > 16 else "")
    return text


def run_summary(scene, renderer, cameras, runs, command=None, asset=None) -> list[tuple[str, str]]:
    """(label, value) rows of the report's "Run" section: what ran, on what, how long."""
    first = runs[-1]  # the run whose maps are written
    config = getattr(first.result, "config", None)
    rows = []
    rows.append(("Asset", asset or scene.path or "the bundled procedural asset (warptex.default_scene)"))
    if command:
        rows.append(("Command", command if isinstance(command, str) else shlex.join([str(c) for c in command])))
    rows.append(("Runs", ", ".join(r.label for r in runs)))
    if config is not None:
        rows.append(("Steps", f"{config.steps} per run" + (f" (phases {'/'.join(f'{x:.0%}' for x in config.phase_split)}"
                                                          " warm-up / alignment / refinement)" if config.multiphase
                                                          and config.use_deformation else "")))
        decay = getattr(config, "lr_decay", 1.0)
        rows.append(("Rates", f"texture {config.texture_lr:g}, grid {config.grid_lr:g}, uncertainty "
                              f"{config.uncertainty_lr:g}" + (f" (decaying to {decay:g}x)" if decay != 1.0 else "")))
        rows.append(("Maps optimized", ", ".join(config.maps)))
        rows.append(("Grid", f"{config.grid_size} x {config.grid_size} nodes per view"))
        colour = _colour_maps_row(first.result, config)
        if colour:
            rows.append(("Colour maps", colour))
    rows.append(("Texture size", _map_sizes(first.textures)))
    rows.append(("Views", f"{len(cameras)} of {cameras.width} x {cameras.height}"))
    tonemap = {0: "none", 1: "ACES"}.get(getattr(renderer, "tonemap", 0), str(getattr(renderer, "tonemap", "")))
    rows.append(("Engine", f"warptex Warp engine, shader {getattr(renderer, 'shader_name', '?')}, tone map {tonemap}, "
                           f"supersample {getattr(renderer, 'supersample', 1)}, "
                           f"{'LDR (saturated to [0, 1])' if getattr(renderer, 'ldr', False) else 'HDR'} frame"))
    rows.append(("Device", describe_device(renderer.device)))
    timing = []
    for run in runs:
        seconds = run.seconds
        history = getattr(run.result, "history", {}) or {}
        if seconds is None and history.get("seconds"):
            seconds = float(history["seconds"][-1])
        steps = int(getattr(run.result, "steps_done", 0) or 0)
        if seconds:
            timing.append(f"{run.label} {seconds:.1f} s, {steps / seconds:.1f} steps/s")
    if timing:
        rows.append(("Duration", "; ".join(timing)))
    from . import __version__

    rows.append(("Written", f"{datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z} by warptex {__version__}"))
    return rows


__all__ = ["ReportRun", "write_view_panels", "run_summary", "describe_device", "DIFFERENCE_MAX"]
