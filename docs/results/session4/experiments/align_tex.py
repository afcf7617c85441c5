import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.failures import shift_views
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
for at in (True,):
    r = fit(case, "multiphase", align_texture=at)
    print("clean", at, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), flush=True)
for kind in ("elastic", "rigid"):
    for px in (2, 4, 8):
        if kind == "elastic":
            c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
            tgt, msk, disp = c.corrupted, c.masks, c.displacements
        else:
            tgt, msk, disp = shift_views(case.clean_train[..., :3], case.clean_train[..., 3], px)
        for at in (False, True):
            r = fit(case, "multiphase", tgt, msk, displacement=disp, align_texture=at)
            print(kind, px, at, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), round(r.get("grid_recovery", 0), 3), flush=True)
