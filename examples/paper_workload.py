"""The paper's workload on one GPU: one 2048^2 base color map, 36 views at 1024^2, 400 steps.

    python examples/paper_workload.py --device cuda:0

Times `multiphase` without per-stage synchronization (the wall time that counts), then once more
with it for the stage breakdown, and prints the achieved memory traffic of the main stages.
Kernel compilation and asset loading are excluded (a 2-step warm-up runs first); the G-buffer of
the training cameras is set up inside the timed region by a fresh engine.
"""
import argparse
import time
from dataclasses import replace

import warp as wp

from warptex.bench import SIZES, make, run, stage_table
from warptex.config import preset
from warptex.engine import Renderer
from warptex.optimize import optimize


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args()
    size = replace(SIZES["paper"], steps=args.steps)
    renderer, case = make(size, args.device)
    config = preset("multiphase", steps=size.steps, maps=("base_color",), log_every=size.steps,
                    grid_size=size.grid_size)
    optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2), textures=case.start_textures)
    fresh = Renderer(renderer.scene, device=args.device)  # G-buffer setup counts
    wp.synchronize_device(args.device)
    t0 = time.perf_counter()
    optimize(fresh, case.train, case.targets, case.masks, config, textures=case.start_textures, profile=False)
    wp.synchronize_device(args.device)
    wall = time.perf_counter() - t0
    peak = wp.get_mempool_used_mem_high(args.device) / 2**30
    print(f"multiphase, paper workload: {wall:.2f} s for {size.steps} steps "
          f"({size.steps / wall:.1f} steps/s), peak mempool {peak:.2f} GiB, {wp.get_device(args.device).name}")
    row = run(case, "multiphase", size, args.device, with_flip=False, profile=True)
    print(stage_table([row]))
    print({k: round(v, 2) for k, v in row.items() if "psnr" in k or "ssim" in k})
    # Bytes each stage must move at least once per view-step (float32): render reads the
    # G-buffer (~60 B/px) and writes rgba (16 B/px); loss reads 3 images + target + s + weight and
    # writes 3 floats (~80 B/px); scatter reads response, uv, footprint, weight (~32 B/px).
    px = size.resolution ** 2
    need = {"render": 76 * px * 2, "loss": 80 * px, "scatter": 32 * px}
    t = row["ms_per_view_step"]
    for stage, nbytes in need.items():
        if t[stage] > 0:
            print(f"{stage}: {nbytes / (t[stage] * 1e-3) / 1e12:.2f} TB/s of the ~3.35 TB/s peak (H100 SXM)")


if __name__ == "__main__":
    main()
