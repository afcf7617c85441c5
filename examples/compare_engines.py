"""Warp and OpenGL frames of the same asset compared: PSNR between them, where they differ and
why (coverage at silhouettes, the hardware's level of detail, the rest), and each engine's time
per render and per optimizer step.

    python examples/compare_engines.py [ASSET ...] [--views 12] [--resolution 128] [--env studio]
        [--normal-map off|on|both] [--steps 30] [--device cpu] [--out FIGURES.json] [--markdown TABLE.md]

--normal-map on gives every textured material without one the bench's bump map
(warptex.bench.bumpy_normal_map), so the tangent frames and the normal-map sampling are compared
too; --steps 0 skips the optimizer timing.
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

import warptex as wt
from warptex.bench import bumpy_normal_map
from warptex.engines import make_engine
from warptex.engines.opengl.context import renderer_info
from warptex.jobs import load_asset
from warptex.lights import default_light_rig
from warptex.metrics import psnr


def load(asset: str, normal_map: bool):
    scene = wt.default_scene(texture_size=128, stand=False) if asset == "default" else load_asset(asset)
    if normal_map:
        for mat in scene.materials:
            if mat.base_color is not None and mat.normal is None:
                mat.normal = bumpy_normal_map(mat.base_color.shape[0])
        scene.tangents = None  # recomputed for the normal-mapped triangles
    return scene


def compare(asset: str, normal_map: bool, args) -> dict:
    """The figures of one asset: both engines' frames, uv maps and (steps > 0) timings."""
    from warptex.imageio import linear_to_srgb

    scene = load(asset, normal_map)
    center, radius = scene.bounding_sphere()
    cams = wt.fibonacci_cameras(center, radius, count=args.views, width=args.resolution, height=args.resolution)
    figures = {"asset": asset, "normal_map": normal_map, "env": args.env, "shader": "standard", "tonemap": "aces",
               "views": args.views, "resolution": args.resolution, "opengl": renderer_info()}
    frames, uvmaps = {}, {}
    rig = default_light_rig(args.env)  # one rig for both engines
    for name in ("warp", "opengl"):
        engine = make_engine(name, scene, shader="standard", tonemap="aces", lights=rig, device=args.device)
        frames[name] = np.asarray(engine.render_numpy(cams))
        uvmaps[name] = engine.uv_map(cams)
        if args.steps <= 0:
            continue
        t0 = time.perf_counter()
        for _ in range(5):
            engine.render_numpy(cams, {"base_color": engine.textures["base_color"] + 0.0})  # a changed map
        figures[f"{name}_render_ms"] = 1e3 * (time.perf_counter() - t0) / 5
        targets = frames[name]
        config = wt.preset("multiphase", steps=args.steps, maps=("base_color",), log_every=args.steps)
        wt.optimize(engine, cams, targets, None, replace(config, steps=2))
        t0 = time.perf_counter()
        wt.optimize(engine, cams, targets, None, config)
        figures[f"{name}_step_ms"] = 1e3 * (time.perf_counter() - t0) / args.steps

    a, b = frames["warp"], frames["opengl"]
    # PSNR on sRGB values of the LDR frames (metrics.psnr encodes), mean over views.
    figures["psnr_full_frame"] = psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1))
    on = (a[..., 3] > 0) & (b[..., 3] > 0)  # silhouette pixels one engine covers and the other not: out
    figures["coverage_mismatch_pixels"] = int((a[..., 3] != b[..., 3]).sum())
    figures["psnr_object"] = psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1), mask=on)
    a_s, b_s = linear_to_srgb(np.clip(a[..., :3], 0, 1)), linear_to_srgb(np.clip(b[..., :3], 0, 1))
    err = np.abs(a_s - b_s).max(-1)
    lod_a = uvmaps["warp"].lod["base_color"].numpy().reshape(a.shape[:3])
    lod_b = uvmaps["opengl"].lod["base_color"].numpy().reshape(a.shape[:3])
    textured = on & (uvmaps["warp"].material.numpy().reshape(a.shape[:3]) >= 0)
    dlod = np.abs(lod_a - lod_b)
    figures["lod_difference_mean"] = float(dlod[textured].mean())
    figures["lod_difference_p99"] = float(np.percentile(dlod[textured], 99))
    figures["lod_warp_mean"] = float(lod_a[textured].mean())
    figures["lod_opengl_mean"] = float(lod_b[textured].mean())
    small, large = textured & (dlod < 0.05), textured & (dlod >= 0.05)
    figures["mean_abs_srgb_error_lod_close"] = float(err[small].mean()) if small.any() else None
    figures["mean_abs_srgb_error_lod_apart"] = float(err[large].mean()) if large.any() else None
    figures["max_abs_srgb_error_object"] = float(err[on].max())
    return figures


def markdown(rows: list[dict]) -> str:
    """One table row per (asset, normal map) comparison."""
    lines = [f"Warp vs OpenGL frames (`examples/compare_engines.py`), standard shader + ACES, --env {rows[0]['env']}, "
             f"{rows[0]['views']} views at {rows[0]['resolution']}^2; OpenGL: {rows[0]['opengl']}. PSNR on sRGB, "
             "object pixels covered in both engines (silhouette mismatches excluded), mean over views.", "",
             "| asset | normal map | PSNR object (dB) | PSNR full frame (dB) | coverage mismatch px | mean abs sRGB "
             "err, LOD close / apart | max abs sRGB err | LOD diff mean / p99 |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        close, apart = (f"{r[k]:.4f}" if r[k] is not None else "-" for k in
                        ("mean_abs_srgb_error_lod_close", "mean_abs_srgb_error_lod_apart"))
        lines.append(f"| {r['asset']} | {'on' if r['normal_map'] else 'off'} | {r['psnr_object']:.2f} | "
                     f"{r['psnr_full_frame']:.2f} | {r['coverage_mismatch_pixels']} | {close} / {apart} | "
                     f"{r['max_abs_srgb_error_object']:.3f} | {r['lod_difference_mean']:.3f} / "
                     f"{r['lod_difference_p99']:.3f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("assets", nargs="*", default=["default"])
    parser.add_argument("--views", type=int, default=12)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--env", default="studio", help="FILE|studio|none, the same rig for both engines")
    parser.add_argument("--normal-map", choices=("off", "on", "both"), default="off")
    parser.add_argument("--steps", type=int, default=30, help="optimizer steps timed per engine (0: no timing)")
    parser.add_argument("--device", default=None)
    parser.add_argument("--out", default=None, help="also write the figures as JSON")
    parser.add_argument("--markdown", default=None, help="also write a table of the PSNRs as Markdown")
    args = parser.parse_args()

    settings = {"off": (False,), "on": (True,), "both": (False, True)}[args.normal_map]
    rows = []
    for asset in args.assets:
        for normal_map in settings:
            figures = compare(asset, normal_map, args)
            rows.append(figures)
            print(f"-- {asset}, normal map {'on' if normal_map else 'off'}")
            for k, v in figures.items():
                print(f"{k}: {v:.4f}" if isinstance(v, float) else f"{k}: {v}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows if len(rows) > 1 else rows[0], f, indent=1)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown(rows))


if __name__ == "__main__":
    main()
