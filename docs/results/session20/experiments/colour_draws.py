"""The colour suite over three draws of the standard corruption with a colour-map override
(issue 10's casts; results.txt item 3's lead). usage: python colour_draws.py ASSET OUT.json
[overrides-json]"""
import json, sys
from warptex import bench_quality as bq

asset = None if sys.argv[1] == "default" else sys.argv[1]
ov = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu", overrides=ov)
rows = bq.suite_colour(case, draws=3)
json.dump({"asset": sys.argv[1], "overrides": ov, "rows": rows}, open(sys.argv[2], "w"), indent=1, default=float)
for r in rows:
    print(f"{r['method'][:60]:60s} {r['train_psnr_masked']:.2f} {r['heldout_psnr_masked']:.2f} {r.get('tint')}")
