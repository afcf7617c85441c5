"""Session 40: per view, the share of the object's pixels with a channel at or below CLIP_LOW
(1e-4, kernels/colour.py) in the quick cast case (standard corruption draw 0, views 1, 4, 7, ...
cast as bench_quality._cast_views does), uncast views and cast views apart: how far a gate on
that share (OptimizeConfig.colour_clipped_share) can tell a cast that clips from the dark texels every asset has.
usage: [SIZE=quick] [DEVICE=cpu] clip_share.py ASSET [ASSET ...]"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq

for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[os.environ.get("SIZE", "quick")],
                           os.environ.get("DEVICE", "cpu"))
    std, msk, _ = bq._standard_corruption(case, 0)
    obj = case.clean_train[..., 3] > 0.5
    cast = np.zeros(len(std), bool); cast[1::3] = True
    for kind in ("none", "hue", "exposure", "white_balance", "mixed"):
        tgt = std if kind == "none" else bq._cast_views(std, kind)
        share = np.array([((tgt[v] <= 1e-4).any(-1) & obj[v]).sum() / max(obj[v].sum(), 1) for v in range(len(std))])
        print(json.dumps({"asset": asset[-14:], "kind": kind,
                          "uncast_max": round(float(share[~cast].max()), 5), "uncast_mean": round(float(share[~cast].mean()), 5),
                          "cast_min": round(float(share[cast].min()), 5), "cast_max": round(float(share[cast].max()), 5), "cast_mean": round(float(share[cast].mean()), 5)}), flush=True)
