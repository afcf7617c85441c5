"""Session 37: fresh-engine runs of the speed workload in one process, alternating the memory
pool's release threshold as optimize sets it (kept) and as Warp leaves it (0). usage: ab.py DEVICE [REPEATS]"""
import contextlib, json, sys, time
from dataclasses import replace
import warp as wp
from warptex import bench
import importlib
opt = importlib.import_module("warptex.optimize")

device = sys.argv[1]; repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
import os
size = bench.SIZES["paper"]
if os.environ.get("RES"):  # a smoke test on the CPU
    size = replace(size, resolution=int(os.environ["RES"]), texture=256, steps=20)
renderer, case = bench.make(size, device)
config = bench._speed_config(size)
opt.optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2), textures=case.start_textures)
renderer.release_caches()
has_kept = hasattr(opt, "kept_pool")
dev = wp.get_device(device)
setp = (lambda t: wp.set_mempool_release_threshold(dev, t)) if dev.is_cuda else (lambda t: None)
out = []
for r in range(repeats):
    for mode in ("kept", "zero"):
        if has_kept:
            opt.kept_pool = (lambda d: contextlib.nullcontext()) if mode == "zero" else __import__("warptex.device", fromlist=["kept_pool"]).kept_pool
            setp(0)
        else:  # the old code: the caller sets the threshold around the run
            setp(int(dev.total_memory) if mode == "kept" else 0)
        wall, result, peak, own = bench._timed_fresh_run(renderer, case.train, case.targets, case.masks, config,
                                                         case.start_textures, device, False)
        result._device_state = None
        setp(0)
        row = {"code": "new" if has_kept else "old", "mode": mode, "repeat": r, "wall_s": round(wall, 3),
               "peak_gib": None if peak is None else round(peak / 2**30, 3)}
        print(json.dumps(row), flush=True)
