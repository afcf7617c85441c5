"""Warp and OpenGL frames of the same asset compared: PSNR between them, where they differ and
why (coverage at silhouettes, the hardware's level of detail, the rest), and each engine's time
per render and per optimizer step.

    python examples/compare_engines.py [ASSET] [--views 12] [--resolution 128] [--device cpu]
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

import warptex as wt
from warptex.engines import make_engine
from warptex.engines.opengl.context import renderer_info
from warptex.jobs import load_asset
from warptex.metrics import psnr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("asset", nargs="?", default="default")
    parser.add_argument("--views", type=int, default=12)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--steps", type=int, default=30, help="optimizer steps timed per engine")
    parser.add_argument("--device", default=None)
    parser.add_argument("--out", default=None, help="also write the figures as JSON")
    args = parser.parse_args()

    from warptex.imageio import linear_to_srgb

    scene = wt.default_scene(texture_size=128, stand=False) if args.asset == "default" else load_asset(args.asset)
    center, radius = scene.bounding_sphere()
    cams = wt.fibonacci_cameras(center, radius, count=args.views, width=args.resolution, height=args.resolution)
    figures = {"asset": args.asset, "views": args.views, "resolution": args.resolution, "opengl": renderer_info()}
    frames, uvmaps = {}, {}
    rig = wt.default_light_rig("none")  # the point rig for both: the OpenGL engine has no image-based lighting
    for name in ("warp", "opengl"):
        engine = make_engine(name, scene, shader="standard", tonemap="aces", lights=rig, device=args.device)
        frames[name] = np.asarray(engine.render_numpy(cams))
        uvmaps[name] = engine.uv_map(cams)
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
        print(f"{name}: {figures[f'{name}_render_ms']:.1f} ms per render (changed base colour), "
              f"{figures[f'{name}_step_ms']:.1f} ms per multiphase step ({args.views} x {args.resolution}^2)")

    a, b = frames["warp"], frames["opengl"]
    # PSNR on sRGB values of the LDR frames (metrics.psnr encodes), mean over views.
    figures["psnr_full_frame"] = psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1))
    on = (a[..., 3] > 0) & (b[..., 3] > 0)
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
    for k, v in figures.items():
        print(f"{k}: {v:.4f}" if isinstance(v, float) else f"{k}: {v}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(figures, f, indent=1)


if __name__ == "__main__":
    main()
