"""The rate sweep (--suite rates --draws 3, quick size) with texture_gradient_blur=4 in every fit."""
import json, sys
from warptex import bench_quality as bq
asset = None if sys.argv[1] == "default" else sys.argv[1]
rows = bq.run_quality_suite("rates", "quick", "cpu", asset=asset, overrides={"texture_gradient_blur": 4.0}, draws=3)
json.dump(rows, open(sys.argv[2], "w"), default=float, indent=1)
for r in rows:
    print(r["method"], round(r["train_psnr_masked"], 2), r.get("draw_train_psnr"), flush=True)
