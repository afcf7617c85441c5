import sys, json, time, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _metrics
from warptex.failures import hallucinate
from warptex.initialization import initial_textures, BackprojectConfig
asset = sys.argv[1] if sys.argv[1] != "default" else None
frac = float(sys.argv[2]); bpc = json.loads(sys.argv[3]); methods = sys.argv[4].split(",")
extra = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy()
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], frac, "box", np.random.default_rng([0, v, 3]))
t0 = time.time()
st = initial_textures(case.renderer, case.train, tgt, case.masks, "backproject", case.start_textures, BackprojectConfig(**bpc))
m = _metrics(case, st)
print(sys.argv[1:4], "backproject train %.2f held %.2f %.1fs" % (m["train_psnr_masked"], m["heldout_psnr_masked"], time.time() - t0), flush=True)
for meth in methods:
    t0 = time.time()
    row = fit(case, meth, tgt, start=st, **extra)
    print(sys.argv[1:], meth, "train %.2f held %.2f" % (row["train_psnr_masked"], row["heldout_psnr_masked"]), "%.0fs" % (time.time() - t0), flush=True)
