import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _standard_corruption, _metrics
from warptex.initialization import initial_textures
from warptex.failures import hallucinate
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
variants = {"pixel": dict(uncertainty_start="pixel"), "view": dict(uncertainty_start="view")}
def P(tag, r): print(tag, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r["train_ssim_masked"], 4), flush=True)
for vn, kw in variants.items():
    P(f"{vn} clean uncertainty", fit(case, "uncertainty", **kw))
    P(f"{vn} clean multiphase", fit(case, "multiphase", **kw))
    for f in (0.1, 0.3, 0.5):
        tgt = case.clean_train[..., :3].copy()
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, "box", np.random.default_rng([0, v, 3]))
        P(f"{vn} box{f} multiphase", fit(case, "multiphase", tgt, **kw))
    targets, masks, disp = _standard_corruption(case)
    for name in ("asset", "backproject"):
        start = initial_textures(case.renderer, case.train, targets, masks, method=name, start=case.true_textures)
        P(f"{vn} start {name}", _metrics(case, start) | {})
        P(f"{vn} from {name}", fit(case, "multiphase", targets, masks, start=start, displacement=disp, **kw))
