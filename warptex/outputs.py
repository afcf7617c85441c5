"""Writes an optimization's results as files people look at: maps, heatmaps, warped targets,
the convergence plot, the optimized GLB and the HTML report. Every file is written atomically."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .jobs import write_json


def write_outputs(out, scene, renderer, cameras, targets, result, before_textures=None, metrics=None,
                  title="warptex optimization") -> dict:
    """Write everything about `result` under the existing folder `out`; returns the paths written.

    out/textures/{map}_{material}.png|.exr (after; EXR float32 linear) and _before.png,
    out/optimized.glb, out/uncertainty/uncertainty_{view}.png, out/warped/warped_{view}.png and
    grid_{view}.png, out/views/ (target, before, after previews), out/grids.npz (grids [V,g,g,2]
    float32, uncertainty [V,H,W] float16), out/history.json, out/convergence.png, out/report.html.
    The textures and the GLB come first: they are what an interrupted run must not lose.
    """
    from .export import export_glb
    from .imageio import atomic_write, write_exr, write_png
    from .plots import convergence_plot, deformation_grid_image, save_preview, uncertainty_heatmap
    from .report import write_report

    out = Path(out)
    for sub in ("textures", "uncertainty", "warped", "views"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    V = len(cameras)
    before_textures = before_textures if before_textures is not None else renderer.textures

    # Texture maps, before and after, per material.
    maps = []
    for name in result.textures.names():
        srgb = name == "base_color"  # roughness and metallic are data, not colours
        for m in range(len(scene.materials)):
            after = result.textures.image(name, m)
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
    export_glb(scene, out / "optimized.glb", textures=result.textures)

    def write_npz(tmp: str) -> None:
        # A file object: given a name, numpy would append ".npz" to the temporary's.
        with open(tmp, "wb") as f:
            np.savez_compressed(f, grids=np.asarray(result.grids, np.float32),
                                uncertainty=np.asarray(result.uncertainty).astype(np.float16))

    atomic_write(out / "grids.npz", write_npz)
    write_json(out / "history.json", result.history)

    # Renders before and after, per view.
    renders_before = renderer.render_numpy(cameras, before_textures)
    renders_after = renderer.render_numpy(cameras, result.textures)
    coverage = renders_after[..., 3]
    views = []
    for v in range(V):
        tag = f"{v:03d}"
        save_preview(targets[v], out / "views" / f"target_{tag}.png")
        save_preview(result.warped_targets[v], out / "warped" / f"warped_{tag}.png")
        save_preview(renders_before[v], out / "views" / f"before_{tag}.png")
        save_preview(renders_after[v], out / "views" / f"after_{tag}.png")
        uncertainty_heatmap(result.uncertainty[v], out / "uncertainty" / f"uncertainty_{tag}.png",
                            mask=coverage[v] > 0)
        deformation_grid_image(result.grids[v], cameras.height, cameras.width,
                               out / "warped" / f"grid_{tag}.png", background=result.warped_targets[v])
        views.append({"name": f"view {v}", "target": f"views/target_{tag}.png",
                      "warped": f"warped/warped_{tag}.png", "before": f"views/before_{tag}.png",
                      "after": f"views/after_{tag}.png", "uncertainty": f"uncertainty/uncertainty_{tag}.png",
                      "grid": f"warped/grid_{tag}.png"})

    convergence = None
    if len(result.history.get("step", ())) > 0:  # a run interrupted in its first step has no curve
        convergence_plot(result.history, out / "convergence.png", title=title)
        convergence = "convergence.png"
    notes = ""
    if getattr(result, "interrupted", False):
        notes = f"Interrupted after {result.steps_done} steps: these are the results of the last finished step."
    report = write_report(out, title, views=views, maps=maps, convergence=convergence, metrics=metrics,
                          notes=notes)
    return {"report": report, "views": views, "maps": maps}
