"""Writes an optimization's results as files people look at: maps, heatmaps, warped targets,
the convergence plot, the optimized GLB and the HTML report. Every file is written atomically."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .jobs import write_json


def write_outputs(out, scene, renderer, cameras, targets, result, before_textures=None, metrics=None,
                  title="warptex optimization") -> dict:
    """Write everything about `result` under `out`; returns the paths written (for the report)."""
    from .export import export_glb
    from .imageio import write_exr, write_png
    from .plots import convergence_plot, deformation_grid_image, save_preview, uncertainty_heatmap
    from .report import write_report

    out = Path(out)
    for sub in ("textures", "uncertainty", "warped", "views"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    V = len(cameras)
    before_textures = before_textures if before_textures is not None else renderer.textures
    coverage = None

    # Texture maps, before and after, per material.
    maps = []
    for name in result.textures.names():
        for m in range(len(scene.materials)):
            after = result.textures.image(name, m)
            if after is None:
                continue
            stem = f"{name}_{m}"
            before = before_textures.image(name, m)
            img = after if after.ndim == 3 else after[..., None]
            write_png(out / "textures" / f"{stem}.png", img, bits=8, srgb=(name == "base_color"))
            write_exr(out / "textures" / f"{stem}.exr", img.astype(np.float32))
            entry = {"name": f"{name} (material {m})", "after": f"textures/{stem}.png", "before": None}
            if before is not None:
                b = before if before.ndim == 3 else before[..., None]
                write_png(out / "textures" / f"{stem}_before.png", b, bits=8, srgb=(name == "base_color"))
                entry["before"] = f"textures/{stem}_before.png"
            maps.append(entry)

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

    tmp = out / ".grids.npz.tmp.npz"
    np.savez_compressed(tmp, grids=result.grids, uncertainty=result.uncertainty.astype(np.float16))
    tmp.replace(out / "grids.npz")
    write_json(out / "history.json", result.history)
    convergence_plot(result.history, out / "convergence.png", title=title)
    export_glb(scene, out / "optimized.glb", textures=result.textures)
    report = write_report(out, title, views=views, maps=maps, convergence="convergence.png", metrics=metrics)
    return {"report": report, "views": views, "maps": maps}
