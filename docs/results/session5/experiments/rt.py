import sys
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _standard_corruption
asset = sys.argv[1]; over = eval(sys.argv[2]); which = sys.argv[3].split(",")
case = quality_case(None if asset == "default" else asset, QUALITY_SIZES["quick"], "cpu", overrides=over)
if "clean" in which:
    r = fit(case, "plain"); print(asset[-10:], over, "plain clean", round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), flush=True)
    r = fit(case, "multiphase"); print(asset[-10:], over, "multi clean", round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), flush=True)
if "corrupt" in which:
    t, m, d = _standard_corruption(case)
    r = fit(case, "multiphase", t, m, displacement=d); print(asset[-10:], over, "multi corrupt", round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), flush=True)
