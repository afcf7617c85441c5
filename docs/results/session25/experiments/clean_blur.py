"""Clean targets at the quick size with `texture_gradient_blur` 4: plain and multiphase, train /
held-out PSNR (masked), against the clean suite's rows without it.
usage: clean_blur.py ASSET...   (ASSET "default" = the bundled asset)"""
import json, sys
from warptex import bench_quality as bq

for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
    for method in ("plain", "multiphase"):
        row = bq.fit(case, method, texture_gradient_blur=4)
        print(json.dumps({"asset": asset[-12:], "method": method, "blur": 4, "train": round(row["train_psnr_masked"], 2),
                          "heldout": round(row["heldout_psnr_masked"], 2)}), flush=True)
