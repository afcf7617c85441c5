import sys, importlib, numpy as np, time
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _metrics
from warptex.config import preset
opt = importlib.import_module("warptex.optimize")
asset = sys.argv[1] if len(sys.argv) > 1 else None
method = sys.argv[2] if len(sys.argv) > 2 else "multiphase"
extra = eval(sys.argv[3]) if len(sys.argv) > 3 else {}
case = quality_case(None if asset in (None, "default") else asset, QUALITY_SIZES["quick"], "cpu")
cfg = preset(method, maps=("base_color",), **extra)
rms = []
def cb(step, st):
    if step % 20 == 0 or step == cfg.steps - 1:
        g = st["grids"].offsets_numpy()
        rms.append((step, float(np.sqrt((g ** 2).sum(-1).mean())), float(np.abs(g).max())))
t = time.time()
r = opt.optimize(case.renderer, case.train, case.targets, case.masks, cfg, textures=case.start_textures, callback=cb)
m = _metrics(case, r.textures)
print(asset, method, extra, {k: round(v, 2) for k, v in m.items() if isinstance(v, float)}, f"{time.time()-t:.0f}s")
print(" ".join(f"{s}:{a:.3f}/{b:.2f}" for s, a, b in rms))
