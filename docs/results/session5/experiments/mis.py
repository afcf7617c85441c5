import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.failures import shift_views
asset = sys.argv[1]; over = eval(sys.argv[2]); cases = sys.argv[3].split(",")
case = quality_case(None if asset == "default" else asset, QUALITY_SIZES["quick"], "cpu", overrides=over)
for cs in cases:
    if cs == "clean":
        row = fit(case, "multiphase")
    else:
        kind, px = cs[0], int(cs[1:])
        if kind == "e":
            c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
            tgt, msk, disp = c.corrupted, c.masks, c.displacements
        else:
            tgt, msk, disp = shift_views(case.clean_train[..., :3], case.clean_train[..., 3], px)
        row = fit(case, "multiphase", tgt, msk, displacement=disp)
    print(asset[-12:], over, cs, round(row["train_psnr_masked"], 2), round(row["heldout_psnr_masked"], 2), row.get("grid_recovery"), flush=True)
