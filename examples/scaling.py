"""Time the optimize loop against views, image size and texture size (issue 6's scaling table).

    python examples/scaling.py --device cuda:0 --steps 50

Targets are clean renders (the loop's cost does not depend on their content); timings exclude
kernel compilation (a 2-step warm-up runs first) and include the G-buffer setup.
"""
import argparse
import time
from dataclasses import replace

import warp as wp

from warptex.cameras import fibonacci_cameras
from warptex.config import preset
from warptex.device import resolve_device
from warptex.engine import Renderer
from warptex.optimize import optimize
from warptex.procedural import default_scene


def time_loop(scene_cache, texture, views, resolution, steps, device, name="multiphase"):
    if texture not in scene_cache:
        scene_cache[texture] = default_scene(texture_size=texture, stand=False)
    scene = scene_cache[texture]
    renderer = Renderer(scene, device=device)
    c, r = scene.bounding_sphere()
    cams = fibonacci_cameras(c, r, views, resolution, resolution)
    targets = renderer.render_numpy(cams)
    config = preset(name, steps=steps, maps=("base_color",), log_every=steps, grid_size=64)
    optimize(renderer, cams, targets[..., :3], targets[..., 3], replace(config, steps=2))
    fresh = Renderer(scene, device=device)  # G-buffer setup is part of the timed run
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    optimize(fresh, cams, targets[..., :3], targets[..., 3], config, profile=False)
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    peak = wp.get_mempool_used_mem_high(device) / 2**30 if wp.get_device(device).is_cuda else float("nan")
    return wall, peak


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default=None)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--grid", default="views,resolution,texture")
    ap.add_argument("--case", default=None, help="one case TEXTURE,VIEWS,IMAGE (peak memory is per process)")
    ap.add_argument("--no-header", action="store_true")
    args = ap.parse_args()
    device = resolve_device(args.device)
    cache = {}
    cases = []
    if args.case:
        cases = [tuple(int(x) for x in args.case.split(","))]
        args.grid = ""
    if "views" in args.grid:
        cases += [(2048, v, 1024) for v in (9, 18, 36, 72)]
    if "resolution" in args.grid:
        cases += [(2048, 36, s) for s in (512, 2048)]
    if "texture" in args.grid:
        cases += [(t, 36, 1024) for t in (1024, 4096)]
    if not args.no_header:
        print(f"| texture | views | image | steps | wall s | ms/step | s per 400 steps | peak mempool GiB |  ({wp.get_device(device).name})")
        print("|---|---|---|---|---|---|---|---|")
    for tex, views, res in cases:
        wall, peak = time_loop(cache, tex, views, res, args.steps, device)
        print(f"| {tex} | {views} | {res} | {args.steps} | {wall:.2f} | {1e3 * wall / args.steps:.1f} | "
              f"{400 * wall / args.steps:.2f} | {peak:.2f} |", flush=True)


if __name__ == "__main__":
    main()
