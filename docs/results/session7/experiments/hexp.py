import sys, json, time, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.failures import hallucinate
asset = sys.argv[1] if sys.argv[1] != "default" else None
frac = float(sys.argv[2]); mode = sys.argv[3]; start = sys.argv[4]; method = sys.argv[5]
extra = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy()
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], frac, mode, np.random.default_rng([0, v, 3]))
st = {"flat": None, "true": case.true_textures}[start] if start != "backproject" else None
if start == "backproject":
    from warptex.initialization import initial_textures
    st = initial_textures(case.renderer, case.train, np.concatenate([tgt, case.clean_train[..., 3:]], -1), case.masks, "backproject", case.start_textures) if False else None
t0 = time.time()
row = fit(case, method, tgt, start=st, **extra)
print(sys.argv[1:], "train %.2f held %.2f" % (row["train_psnr_masked"], row["heldout_psnr_masked"]), "%.0fs" % (time.time() - t0), flush=True)
