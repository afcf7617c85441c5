"""Writes an optimization's results as files people look at: maps, heatmaps, warped targets,
the convergence plot, the optimized GLB and the HTML report. Every file is written atomically."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .jobs import write_json


def final_textures(scene, engine, cameras, textures, before_textures=None, maps=None,
                   dilate_gutter: bool = True, fill_unseen: bool = False):
    """The maps as they are written: `textures` (a Textures) with unseen texels and gutters fixed.

    For every map in `maps` (default: all of `textures`) and every material that has it:
    coverage = `seams.texel_coverage` over `cameras` (int32 [Ht, Wt], views whose pixel
    footprints reach each texel); a texel is *seen* when it is within one texel of a covered one
    (the bilinear taps of the footprint samples, which the optimizer moves). Unseen texels take
    `before_textures`' value (the optimizer's start: its mip-aware gradients reach texels no
    footprint does and would let them drift) or, with `fill_unseen`, a smooth fill from the seen
    ones (`seams.fill_unseen`). Then, with `dilate_gutter`, every unseen texel whose centre is in
    no UV triangle (`seams.island_mask`, margin 0) is filled from the islands outwards
    (`seams.dilate_gutter`), so bilinear and mip sampling never read background. Seen texels are
    never changed. Maps not in `maps` are copied as they are.

    Returns (Textures, coverage {material: int32 [Ht, Wt]}, of the base colour map where the
    material has one, else of its first map in `maps`). Coverage and island masks are computed
    once per material and map size.
    """
    from scipy import ndimage

    from . import seams
    from .threads import in_threads

    final = textures.copy()
    before = before_textures if before_textures is not None else engine.textures
    names = [n for n in final.names() if maps is None or n in maps]
    counts, seens, islands, coverage, jobs = {}, {}, {}, {}, []
    for name in names:  # MAP_NAMES order: base colour first
        layout = final.layouts[name]
        for m in range(len(layout.offsets)):
            if not layout.has(m):
                continue
            key = (m, int(layout.heights[m]), int(layout.widths[m]))
            if key not in counts:
                counts[key] = seams.texel_coverage(engine, cameras, layout, m)
                seens[key] = ndimage.maximum_filter(counts[key] > 0, size=3, mode="wrap")
                if dilate_gutter:
                    # margin 0: the rim texels just outside the triangles hold the asset's
                    # background where no view reads them; they are gutter, not island.
                    islands[key] = seams.island_mask(scene, m, key[1], key[2], margin=0.0) | seens[key]
            coverage.setdefault(m, counts[key])
            jobs.append((name, m, key))

    def fix(j):
        name, m, key = jobs[j]
        seen = seens[key]
        image = final.image(name, m)
        start = before.image(name, m) if name in before and before.layouts[name].has(m) else None
        if fill_unseen:
            fixed = seams.fill_unseen(image, seen)
        elif start is not None and start.shape == image.shape:
            fixed = np.where(seen.reshape(seen.shape + (1,) * (image.ndim - 2)), image, start)
        else:
            fixed = image
        if dilate_gutter:
            fixed = seams.dilate_gutter(fixed, islands[key])
        image[...] = fixed

    # Each map on its own (they share only the read-only coverage and islands), in threads: the
    # gutter dilation of three 2048^2 maps took 4 s one after another.
    in_threads(fix, len(jobs))
    return final, coverage


def _preset_name(config) -> str:
    """The preset a config matches (its switches), for the report's labels."""
    if config is None:
        return "optimized"
    u, g, m = config.use_uncertainty, config.use_deformation, config.multiphase
    if not u and not g:
        return "plain"
    if u and not g:
        return "uncertainty"
    if g and not u:
        return "deformation"
    return "multiphase" if m else "single_phase"


def write_outputs(out, scene, renderer, cameras, targets, result, before_textures=None, metrics=None,
                  title="warptex optimization", dilate_gutter: bool = True, fill_unseen: bool = False,
                  masks=None, label: str | None = None, compare=None, references=None, run_info=None) -> dict:
    """Write everything about `result` under the existing folder `out`; returns the paths written
    ({"report", "views", "maps"}) plus "textures" (the Textures written) and "coverage"
    ({material: int32 [Ht, Wt] view count}).

    before_textures: the optimizer's starting maps (default: the renderer's own).
    dilate_gutter, fill_unseen: how the optimized maps are finished, see `final_textures`
    (default: unseen texels keep their starting value, gutters dilated).

    out/textures/{map}_{material}.png|.exr (after, finished; EXR float32 linear) and _before.png,
    out/textures/coverage_{material}.png (how many views see each texel, `seams.coverage_image`),
    out/textures/untrusted_{map}_{material}.png (with untrusted_fill: the texels it filled, magenta),
    out/optimized.glb, out/uncertainty/uncertainty_{view}.png, out/warped/warped_{view}.png and
    grid_{view}.png, out/views/ (target, reference, before, after previews; diff_ and refdiff_
    difference heat maps; a compared run's files carry its name), out/grids.npz (grids [V,g,g,2]
    float32, uncertainty [V,H,W] float16), out/history.json, out/convergence.png, out/report.html.
    The textures and the GLB come first: they are what an interrupted run must not lose.

    The report (`report_views`, `report`): masks [V,H,W] of the targets (default: the render's
    coverage); label: the run's name (default its preset's); compare: {label: OptimizeResult} of
    other runs on the same targets, shown beside it; references: [V,H,W,4] clean renders of the
    true textures when known; run_info: {"command", "asset", "seconds"} for its "Run" section.
    """
    from .export import export_glb
    from .imageio import atomic_write, write_exr, write_png
    from .plots import convergence_plot
    from .report import write_report
    from .seams import coverage_image

    out = Path(out)
    for sub in ("textures", "uncertainty", "warped", "views"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    V = len(cameras)
    before_textures = before_textures if before_textures is not None else renderer.textures
    config = getattr(result, "config", None)
    optimized = getattr(config, "maps", None)  # maps the optimizer did not touch are written as they are
    textures, texel_views = final_textures(scene, renderer, cameras, result.textures, before_textures, optimized,
                                        dilate_gutter=dilate_gutter, fill_unseen=fill_unseen)

    # Texture maps, before and after, per material.
    maps = []
    for name in textures.names():
        srgb = name in ("base_color", "emissive")  # roughness and metallic are data, not colours
        for m in range(len(scene.materials)):
            after = textures.image(name, m)
            if after is None:
                continue
            stem = f"{name}_{m}"
            img = after if after.ndim == 3 else after[..., None]
            write_png(out / "textures" / f"{stem}.png", img, bits=8, srgb=srgb)
            write_exr(out / "textures" / f"{stem}.exr", img.astype(np.float32))
            entry = {"name": f"{name} (material {m})", "after": f"textures/{stem}.png", "before": None}
            before = before_textures.image(name, m) if name in before_textures else None
            if before is not None:
                b = before if before.ndim == 3 else before[..., None]
                write_png(out / "textures" / f"{stem}_before.png", b, bits=8, srgb=srgb)
                entry["before"] = f"textures/{stem}_before.png"
            maps.append(entry)
    for m, count in texel_views.items():
        write_png(out / "textures" / f"coverage_{m}.png", coverage_image(count), bits=8, srgb=False)
        maps.append({"name": f"coverage (material {m})",
                     "before": None, "after": f"textures/coverage_{m}.png"})
    # Where --untrusted-fill acted: the coverage dimmed, the filled texels magenta.
    for name, per_material in (getattr(result, "untrusted_masks", None) or {}).items():
        for m, filled in per_material.items():
            shown = 0.35 * coverage_image(texel_views[m]) if m in texel_views else np.zeros(filled.shape + (3,), np.float32)
            shown[filled] = (1.0, 0.0, 1.0)
            write_png(out / "textures" / f"untrusted_{name}_{m}.png", shown, bits=8, srgb=False)
            maps.append({"name": f"untrusted texels filled, {name} (material {m}): {int(filled.sum())}",
                         "before": None, "after": f"textures/untrusted_{name}_{m}.png"})
    export_glb(scene, out / "optimized.glb", textures=textures)

    def write_npz(tmp: str) -> None:
        # A file object: given a name, numpy would append ".npz" to the temporary's.
        with open(tmp, "wb") as f:
            V = len(result.grids)
            shifts = result.camera_shifts if result.camera_shifts is not None else np.zeros((V, 2))
            zooms = result.camera_zooms if result.camera_zooms is not None else np.ones(V)
            rolls = result.camera_rolls if result.camera_rolls is not None else np.zeros(V)
            erosions = result.matte_erosions if result.matte_erosions is not None else np.zeros(V)
            colour = result.colour_transforms if result.colour_transforms is not None else np.repeat(np.eye(3, 4)[None], V, 0)
            clipped = result.colour_clipped_views if result.colour_clipped_views is not None else np.zeros(V, bool)
            np.savez_compressed(f, grids=np.asarray(result.grids, np.float32),
                                uncertainty=np.asarray(result.uncertainty).astype(np.float16),
                                camera_shifts=np.asarray(shifts, np.float32),
                                camera_zooms=np.asarray(zooms, np.float32),
                                camera_rolls=np.asarray(rolls, np.float32),
                                matte_erosions=np.asarray(erosions, np.float32),
                                colour_maps=np.asarray(colour, np.float32),
                                colour_clipped_views=np.asarray(clipped, bool))

    atomic_write(out / "grids.npz", write_npz)
    write_json(out / "history.json", result.history)

    # The report: per-view panels of this run and of the runs it is compared with.
    from .report_views import ReportRun, run_summary, write_view_panels

    info = dict(run_info or {})
    label = label or _preset_name(config)
    seconds = info.get("seconds")
    seconds = seconds if isinstance(seconds, dict) else {label: seconds}
    # Compared runs first: a baseline reads before the run it is compared with.
    runs = [ReportRun(name, other.textures, other, seconds=seconds.get(name)) for name, other in (compare or {}).items()]
    runs.append(ReportRun(label, textures, result, seconds=seconds.get(label)))
    if masks is None:
        masks = renderer.render_numpy(cameras, before_textures)[..., 3]
    panels = write_view_panels(out, renderer, cameras, targets, masks, runs, before_textures, references)

    convergence = None
    histories = {r.label: r.result.history for r in runs if len(r.result.history.get("step", ())) > 0}
    if histories:  # a run interrupted in its first step has no curve
        convergence_plot(histories if len(histories) > 1 else next(iter(histories.values())),
                         out / "convergence.png", title=title)
        convergence = "convergence.png"
    notes = ""
    if getattr(result, "interrupted", False):
        notes = f"Interrupted after {result.steps_done} steps: these are the results of the last finished step."
    filled = sum((getattr(result, "untrusted_texels", None) or {}).values())
    if filled:
        notes = (notes + " " if notes else "") + (
            f"{filled} texels whose pixels the uncertainty did not trust, and the texture still disagreed with, "
            "were filled from the trusted texels around them (untrusted_fill).")
    if metrics is None:
        metrics = [{"method": name, **row} for name, row in panels["fit"].items()]
    asset = info.get("asset") or (scene.path if scene.path else "the bundled procedural asset")
    intro = (f"warptex optimized the texture maps of {os.path.basename(str(asset))} so that the engine's "
             f"renders match {V} target images. Targets may be misaligned and contain hallucinated "
             "content: the uncertainty maps show the pixels the optimizer stopped trusting, the "
             "deformation grids the alignment it learned. The maps, optimized.glb and the data behind "
             "this page are in this folder.")
    report = write_report(out, title, views=panels["views"], maps=maps, convergence=convergence, metrics=metrics,
                          notes=notes, run=run_summary(scene, renderer, cameras, runs, command=info.get("command"),
                                                       asset=info.get("asset")),
                          legends=panels["legends"], intro=intro)
    return {"report": report, "views": panels["views"], "maps": maps, "textures": textures, "coverage": texel_views}
