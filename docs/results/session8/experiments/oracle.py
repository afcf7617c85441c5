import sys, json, time, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.failures import hallucinate
asset = sys.argv[1] if sys.argv[1] != "default" else None
frac = float(sys.argv[2]); method = sys.argv[3]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy(); painted = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], painted[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], frac, "box", np.random.default_rng([0, v, 3]))
base = case.masks if case.masks is not None else case.clean_train[..., 3]
m = base * (~painted)
# how many clean views per texel, roughly: per-pixel count not available; print fraction painted
print("painted frac of object", (painted & (case.clean_train[...,3]>0.5)).sum() / (case.clean_train[...,3]>0.5).sum())
row = fit(case, method, tgt, masks=m.astype(np.float32))
print(sys.argv[1:], "oracle train %.2f held %.2f" % (row["train_psnr_masked"], row["heldout_psnr_masked"]), flush=True)
