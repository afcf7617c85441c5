import sys, json, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.failures import hallucinate
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
cases = {"clean": None}
for f in (0.3, 0.5):
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, "box", np.random.default_rng([0, v, 3]))
    cases[f"box{int(f*100)}"] = tgt
for t in [float(x) for x in sys.argv[1:]]:
    for name, tgt in cases.items():
        r = fit(case, "uncertainty", tgt, inlier_threshold=t)
        print(t, name, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r["texture_psnr"], 2), flush=True)
