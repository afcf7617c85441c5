"""The fill's host cost at the paper's map size (2048^2), with small views so the CPU can run it:
one multiphase fit, 40 steps, the fill at the end only, cProfile on fill_untrusted."""
import cProfile, pstats, time, importlib, sys
from warptex import bench_quality as bq
from warptex.config import preset
sys.path.insert(0, "/work/main/docs/results/session27/experiments")
from halves import corrupted
opt = importlib.import_module("warptex.optimize")
import warptex.untrusted as un
size = bq.QualitySize(int(sys.argv[1]) if len(sys.argv) > 1 else 2048, 4, 64, 1)
case = bq.quality_case(None, size, "cpu")
c = corrupted(case, 0, "both")
orig = un.fill_untrusted
stats = {}
def prof(*a, **k):
    p = cProfile.Profile(); t0 = time.perf_counter(); p.enable()
    r = orig(*a, **k); p.disable(); stats["s"] = time.perf_counter() - t0; stats["p"] = p
    return r
opt.fill_untrusted = prof
res = opt.optimize(case.renderer, case.train, c.corrupted, c.masks,
                   preset("multiphase", maps=("base_color",), steps=40, untrusted_fill=0.25, untrusted_at=1.0,
                          untrusted_pull=float("inf")), textures=case.start_textures)
print("fill s", round(stats["s"], 3), res.untrusted_texels)
pstats.Stats(stats["p"]).sort_stats("cumulative").print_stats(25)
