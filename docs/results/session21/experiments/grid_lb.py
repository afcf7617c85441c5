"""One profiled fresh run of the speed suite's paper workload: the grid kernels' CUDA activity
time and the train PSNR (for the register budget of grid_row_normal_equations, env GRID_LB).
usage: python grid_lb.py cuda:0

The register budget is read by an experiment-only edit of kernels/deformation.py (not in main):
    import os as _os
    _LB = tuple(int(x) for x in _os.environ["GRID_LB"].split(",")) if _os.environ.get("GRID_LB") else None
    @wp.kernel(enable_backward=False, **({"launch_bounds": _LB} if _LB else {}))
    def grid_row_normal_equations(...
with WARP_CACHE_PATH set per budget, so that a cached module of another budget is not reused."""
import json, sys
from dataclasses import replace
from warptex import bench
from warptex.bench import make, _speed_config, _timed_fresh_run
from warptex.synthetic import evaluate
from warptex.optimize import optimize
from warptex.profiling import stage_times

device = sys.argv[1]
size = bench.SIZES["paper"]
renderer, case = make(size, device)
config = _speed_config(size)
optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2), textures=case.start_textures)
renderer.release_caches()
holder = {}
def run():
    holder["wall"], holder["result"] = _timed_fresh_run(renderer, case.train, case.targets, case.masks, config,
                                                        case.start_textures, device)[:2]
_, stage_ms, activities = stage_times(run, device)
ev = evaluate(case, holder["result"].textures, with_flip=False)
print(json.dumps({"wall_profiled_s": holder["wall"], "train_psnr_masked": ev["train_psnr_masked"],
                  "grid_ms": stage_ms.get("grid"),
                  "kernels": {k[15:60]: [n, round(ms, 2)] for k, (n, ms) in activities.items() if "grid" in k or "blur" in k or "warp_t" in k}}))
