# Session 10's code (PYTHONPATH=/tmp/s10site) on the mattes suite's targets (bench_quality.matte_targets, copied).
import sys, numpy as np, warp as wp, json
wp.config.quiet = True
from scipy.ndimage import binary_dilation, binary_erosion
import warptex
assert warptex.__file__.startswith("/tmp/s10site"), warptex.__file__
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
cov = case.clean_train[..., 3:4]
over = case.clean_train[..., :3] + (1.0 - cov) * np.float32(1.0)
for kind, op in (("erode", binary_erosion), ("dilate", binary_dilation)):
    for px in (1, 2):
        masks = np.stack([op(m > 0.5, iterations=px) for m in cov[..., 0]]).astype(np.float32)
        row = fit(case, "multiphase", (over * masks[..., None]).astype(np.float32), masks)
        print(json.dumps({"asset": sys.argv[1], "case": f"{kind} {px} px", "train": row["train_psnr_masked"], "heldout": row["heldout_psnr_masked"], "grid_rms_px": row.get("grid_rms_px")}), flush=True)
