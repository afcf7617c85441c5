import sys, numpy as np, time
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.bench_quality import hallucinate
asset = sys.argv[1]; over = eval(sys.argv[2]); methods = sys.argv[3].split(",")
cases = [("box", 0.5), ("box", 0.3), ("paste", 0.5)]
case = quality_case(None if asset == "default" else asset, QUALITY_SIZES["quick"], "cpu", overrides=over)
out = []
row = fit(case, "multiphase", label="clean"); print("clean", round(row["train_psnr_masked"], 2), round(row["heldout_psnr_masked"], 2), flush=True)
for mode, f in cases:
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    for m in methods:
        row = fit(case, m, tgt)
        print(asset[-12:], over, m, mode, f, round(row["train_psnr_masked"], 2), round(row["heldout_psnr_masked"], 2), flush=True)
