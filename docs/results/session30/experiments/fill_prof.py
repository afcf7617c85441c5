"""Where the untrusted fill's time goes on the speed suite's workload (warptex/bench.py suite_speed:
multiphase, `standard`, the paper size): a warm-up fit with the fill (so that its kernels are
compiled and loaded before the clock), then fits with the fill and without, each timed, and the
fill's calls under cProfile (synchronized: each of its stages ends with a host read-back).
usage: fill_prof.py DEVICE SIZE [OVERRIDES_JSON]"""
import cProfile, io, json, pstats, sys, time, importlib
from dataclasses import replace
import warp as wp
from warptex import bench

opt = importlib.import_module("warptex.optimize")
device, size_name = sys.argv[1], sys.argv[2]
extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
size = bench.SIZES[size_name]
renderer, case = bench.make(size, device)
config = bench._speed_config(size)
orig, calls = opt.fill_untrusted, []


def profiled(*a, **k):
    p = cProfile.Profile(); wp.synchronize(); t0 = time.perf_counter(); p.enable()
    r = orig(*a, **k)
    wp.synchronize(); p.disable(); calls.append((time.perf_counter() - t0, p))
    return r


opt.fill_untrusted = profiled
fill = replace(config, untrusted_fill=0.25, **extra)
opt.optimize(renderer, case.train, case.targets, case.masks, replace(fill, steps=8), textures=case.start_textures)
print(json.dumps({"warm_fill_s": [round(c[0], 3) for c in calls]}), flush=True)
for name, cfg in (("off", replace(config, untrusted_fill=0.0)), ("fill", fill), ("off", replace(config, untrusted_fill=0.0)), ("fill", fill)):
    calls.clear(); wp.synchronize(); t0 = time.perf_counter()
    res = opt.optimize(renderer, case.train, case.targets, case.masks, cfg, textures=case.start_textures)
    wp.synchronize(); wall = time.perf_counter() - t0
    ev = bench.evaluate(case, res.textures, with_flip=False)
    print(json.dumps({"run": name, "wall_s": round(wall, 3), "train": round(ev["train_psnr_masked"], 3),
                      "filled": res.untrusted_texels, "fill_calls_s": [round(c[0], 3) for c in calls]}), flush=True)
    for s, p in calls:
        out = io.StringIO(); pstats.Stats(p, stream=out).sort_stats("tottime").print_stats(18)
        print(out.getvalue(), flush=True)
