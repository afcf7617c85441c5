"""Where the time of the paper workload goes: host profile (cProfile) and per-kernel GPU times.

    python examples/profile_workload.py --device cuda:0 [--steps 400]

Runs the paper workload (2048^2 base color, 36 views of 1024^2, multiphase) three times with a
fresh engine each (so the G-buffer setup is included): once timed, once under cProfile (host side:
which Python calls the wall time is spent in, waits on the GPU included), once under Warp's CUDA
activity timing (per kernel / memcpy / memset: count and total GPU milliseconds).
"""
import argparse
import cProfile
import io
import pstats
import time
from dataclasses import replace

import warp as wp

from warptex.bench import SIZES, make
from warptex.config import preset
from warptex.engine import Renderer
from warptex.optimize import optimize
from warptex.profiling import stage_times


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--preset", default="multiphase")
    ap.add_argument("--size", default="paper", choices=sorted(SIZES))
    args = ap.parse_args()
    size = replace(SIZES[args.size], steps=args.steps)
    t0 = time.perf_counter()
    renderer, case = make(size, args.device)
    print(f"case built in {time.perf_counter() - t0:.1f} s")
    config = preset(args.preset, steps=size.steps, maps=("base_color",), log_every=size.steps,
                    grid_size=size.grid_size)
    optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2), textures=case.start_textures)

    def fresh_run(**kw):
        fresh = Renderer(renderer.scene, device=args.device)
        wp.synchronize_device(args.device)
        t = time.perf_counter()
        optimize(fresh, case.train, case.targets, case.masks, config, textures=case.start_textures, **kw)
        wp.synchronize_device(args.device)
        return time.perf_counter() - t

    wall = fresh_run()
    print(f"{args.preset}: {wall:.3f} s for {size.steps} steps on {wp.get_device(args.device).name}")

    # Setup pieces, each synchronized.
    sync = lambda: wp.synchronize_device(args.device)  # noqa: E731
    t = time.perf_counter(); fresh = Renderer(renderer.scene, device=args.device); sync()
    print(f"setup: Renderer() {time.perf_counter() - t:.3f} s")
    t = time.perf_counter(); fresh.uv_map(case.train); sync()
    print(f"setup: uv_map (G-buffer) {time.perf_counter() - t:.3f} s")
    t = time.perf_counter(); fresh.render(case.train); sync()
    print(f"setup: first render {time.perf_counter() - t:.3f} s")
    t = time.perf_counter(); fresh.render(case.train); sync()
    print(f"setup: second render {time.perf_counter() - t:.3f} s")
    t = time.perf_counter()
    optimize(fresh, case.train, case.targets, case.masks, replace(config, steps=1), textures=case.start_textures)
    sync()
    print(f"setup: optimize(steps=1) on a warm engine {time.perf_counter() - t:.3f} s")

    prof = cProfile.Profile()
    prof.enable()
    w2 = fresh_run()
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(30)
    print(f"--- cProfile ({w2:.3f} s wall) by tottime ---")
    print(s.getvalue()[:9000])
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(40)
    print("--- by cumulative ---")
    print(s.getvalue()[:9000])

    w3, _, activities = stage_times(fresh_run, args.device)
    total = sum(ms for _, ms in activities.values())
    print(f"--- CUDA activity ({w3:.3f} s wall, {total / 1e3:.3f} s summed GPU time) ---")
    print("| activity | count | total ms | us per call |")
    print("|---|---|---|---|")
    for name, (n, ms) in sorted(activities.items(), key=lambda kv: -kv[1][1])[:45]:
        print(f"| {name} | {n} | {ms:.1f} | {1e3 * ms / n:.1f} |")

if __name__ == "__main__":
    main()
