"""Suzanne's back-projected start with the blur fell 43.44 -> 30.96 dB in the starts suite
(blur/starts.json). Which part: the blur alone, or the blur with the per-pixel uncertainty start
that a start which is not flat gets (uncertainty_start "auto")? One fit per variant on the starts
suite's targets (the standard corruption, seed 0). usage: python3 bp_blur.py ASSET"""
import json, sys, time
from warptex import bench_quality as bq
from warptex.initialization import initial_textures

case = bq.quality_case(sys.argv[1], bq.QUALITY_SIZES["quick"], "cpu")
tgt, msk, disp = bq._standard_corruption(case, seed=0)
start = initial_textures(case.renderer, case.train, tgt, msk, method="backproject", start=case.true_textures)
for ov in ({}, {"texture_gradient_blur": 4}, {"texture_gradient_blur": 4, "uncertainty_start": "view"},
           {"uncertainty_start": "view"}, {"texture_gradient_blur": 4, "texture_gradient_blur_until": 0.25}):
    t0 = time.time()
    row = bq.fit(case, "multiphase", tgt, msk, start=start, displacement=disp, **ov)
    print(json.dumps({"ov": ov, "train": round(row["train_psnr_masked"], 2), "heldout": round(row["heldout_psnr_masked"], 2),
                      "grid_rms_px": round(row.get("grid_rms_px", 0), 3), "s": round(time.time() - t0)}), flush=True)
