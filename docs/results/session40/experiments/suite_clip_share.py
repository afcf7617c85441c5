"""Session 40: would the colour fits' clipped-share gate (OptimizeConfig.colour_clipped_share,
0.01) fire on the quality suites' targets without a colour cast? Per target set, the largest
share over the views of the pixels where the fit's weights are (the rendered object, clean
alpha > 0.5, and the target's own mask > 0.5) with a channel at or below 1e-4, or at or above 1 - 1e-4 where the whole set is within
[0, 1] (the grids' display-image rule, warptex/deformation.py). A proxy: the optimizer reads the
warped target, which the grids move by a few pixels.
usage: [SIZE=quick] [DEVICE=cpu] suite_clip_share.py ASSET [ASSET ...]"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate

for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[os.environ.get("SIZE", "quick")],
                           os.environ.get("DEVICE", "cpu"))
    obj = case.clean_train[..., 3] > 0.5
    sets = {"clean": (case.clean_train[..., :3], case.masks)}
    for seed in range(3):
        sets[f"standard corruption {seed}"] = bq._standard_corruption(case, seed)[:2]
    for kind in ("erode", "dilate"):
        for px in (1, 2):
            sets[f"matte {kind} {px}"] = bq.matte_targets(case, kind, px)
    for px in (2, 4, 8):
        sets[f"rigid {px} px"] = bq.rendered_shift(case, px)[:2]
    for mode in ("box", "paste"):
        tgt = case.clean_train[..., :3].copy()
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, mode, np.random.default_rng([0, v, 3]))
        sets[f"{mode} 50%"] = (tgt, case.masks)
    for name, (tgt, masks) in sets.items():
        seen = obj & (np.asarray(masks) > 0.5)
        ldr = float(tgt.max()) <= 1.0
        flag = (tgt <= 1e-4).any(-1) | ((tgt >= 1 - 1e-4).any(-1) if ldr else False)
        share = [(flag[v] & seen[v]).sum() / max(seen[v].sum(), 1) for v in range(len(tgt))]
        print(json.dumps({"asset": asset[-14:], "targets": name, "display_image": ldr,
                          "max_share": round(float(max(share)), 5)}), flush=True)
