import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _standard_corruption, _metrics
from warptex.initialization import initial_textures
from warptex.failures import hallucinate
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
def P(tag, r): print(tag, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r["train_ssim_masked"], 4), flush=True)
targets, masks, disp = _standard_corruption(case)
tgt = case.clean_train[..., :3].copy()
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.1, "box", np.random.default_rng([0, v, 3]))
for k in [float(x) for x in sys.argv[1:]]:
    P(f"{k} flat std", fit(case, "multiphase", targets, masks, displacement=disp, uncertainty_floor=k))
    start = initial_textures(case.renderer, case.train, targets, masks, method="asset", start=case.true_textures)
    P(f"{k} asset std", fit(case, "multiphase", targets, masks, start=start, displacement=disp, uncertainty_floor=k))
    P(f"{k} box10", fit(case, "multiphase", tgt, uncertainty_floor=k))
