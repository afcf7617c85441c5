"""The speed suite's paper workload (multiphase, fresh engine, G-buffer setup timed) with the colour
maps started at the identity and from the views' overlap, alternated, 3 fresh runs each: wall
time, peak, train PSNR, and the overlap start's own time (device synchronized around it).
With SIDE=0 in the environment the overlap start reads every pixel (session 22's path).
usage: python speed_overlap.py cuda:0"""
import json, os, sys, time
from dataclasses import replace
import numpy as np
import warp as wp
import importlib
from warptex import bench, colour_overlap
opt_mod = importlib.import_module("warptex.optimize")
from warptex.bench import make, _speed_config, _timed_fresh_run
from warptex.synthetic import evaluate
from warptex.optimize import optimize

device = sys.argv[1]
if os.environ.get("SIDE") == "0":
    colour_overlap.SAMPLE_SIDE = 1 << 30
start_s = []
_orig = opt_mod.overlap_maps
_sv = opt_mod.sampled_views
holder = {"t": 0.0}
def sv(*a, **k):
    wp.synchronize_device(device); t0 = time.perf_counter(); out = _sv(*a, **k); holder["t"] += time.perf_counter() - t0; return out
def om(*a, **k):
    t0 = time.perf_counter(); out = _orig(*a, **k); holder["t"] += time.perf_counter() - t0; return out
opt_mod.sampled_views, opt_mod.overlap_maps = sv, om
size = bench.SIZES[os.environ.get("SIZE", "paper")]
renderer, case = make(size, device)
base = _speed_config(size)
if os.environ.get("STEPS"):
    base = replace(base, steps=int(os.environ["STEPS"]))
configs = {"identity": base, "overlap": replace(base, colour_init="overlap")}
for c in configs.values():
    optimize(renderer, case.train, case.targets, case.masks, replace(c, steps=2), textures=case.start_textures)
renderer.release_caches()
rows = {k: [] for k in configs}
for rep in range(3):
    for name, c in configs.items():
        holder["t"] = 0.0
        wall, result, peak, own = _timed_fresh_run(renderer, case.train, case.targets, case.masks, c, case.start_textures, device)
        ev = evaluate(case, result.textures, with_flip=False)
        rows[name].append({"wall_s": wall, "peak_gib": None if peak is None else peak / 2**30,
                           "train_psnr_masked": ev["train_psnr_masked"], "overlap_start_s": holder["t"]})
        result._device_state = None
        print(name, json.dumps(rows[name][-1]), flush=True)
print(json.dumps({"side": colour_overlap.SAMPLE_SIDE, "median_wall_s": {k: float(np.median([r["wall_s"] for r in v])) for k, v in rows.items()},
                  "rows": rows}))
