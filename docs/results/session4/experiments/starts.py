import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _standard_corruption, _metrics
from warptex.initialization import initial_textures
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
targets, masks, disp = _standard_corruption(case)
for name in ("asset", "flat", "backproject"):
    start = initial_textures(case.renderer, case.train, targets, masks, method=name, start=case.true_textures)
    b = _metrics(case, start)
    for rpe in [float(x) for x in sys.argv[1:]]:
        r = fit(case, "multiphase", targets, masks, start=start, displacement=disp, rate_per_error=rpe)
        print(name, rpe, "start", round(b["train_psnr_masked"], 2), round(b["train_ssim_masked"], 3), "end", round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r["train_ssim_masked"], 3), flush=True)
r = fit(case, "plain")
print("plain clean", round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2))
