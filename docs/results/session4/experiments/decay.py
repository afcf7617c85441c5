import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.failures import shift_views
asset = sys.argv[1] if sys.argv[1] != "default" else None
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
def P(tag, r): print(tag, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r.get("grid_rms_px", 0), 4), round(r.get("grid_recovery", 0), 3), flush=True)
for k in [float(x) for x in sys.argv[2:]]:
    P(f"{k} clean", fit(case, "multiphase", grid_decay=k))
    c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=4, amplitude_jitter=0.0, box_count_range=(0, 0)))
    P(f"{k} elastic4", fit(case, "multiphase", c.corrupted, c.masks, displacement=c.displacements, grid_decay=k))
    tgt, msk, disp = shift_views(case.clean_train[..., :3], case.clean_train[..., 3], 2)
    P(f"{k} rigid2", fit(case, "multiphase", tgt, msk, displacement=disp, grid_decay=k))
