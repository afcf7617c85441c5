"""AUC of the backprojection's consensus residual as a detector of boxed pixels."""
import sys, time, json
import numpy as np
import os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session33/experiments"))
from hal_case import half_boxed  # noqa: E402
from warptex.initialization import backproject, BackprojectConfig
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from detect_util import auc  # noqa: E402

asset = sys.argv[1]
case, tgt, boxed, obj = half_boxed(asset, int(sys.argv[2]) if len(sys.argv) > 2 else 12)
for iters, scale in [(1, 0.1), (5, 0.1), (10, 0.05), (20, 0.03)]:
    t0 = time.time()
    cfg = BackprojectConfig(robust_iterations=iters, robust_scale=scale)
    bp = backproject(case.renderer, case.train, tgt, case.masks, case.start_textures, cfg)
    tex = case.start_textures.copy()
    for m, im in bp.base_color.items():
        tex.image("base_color", m)[...] = im
    r = case.renderer.render_numpy(case.train, tex.data)[..., :3]
    res = np.sqrt(((r - tgt) ** 2).mean(-1))
    a = auc(res, boxed & obj, ~boxed & obj)
    # fraction of boxed pixels caught when a third of clean... report thresholds
    thr = np.quantile(res[~boxed & obj], 0.9)
    print(json.dumps({"asset": asset[-10:], "iters": iters, "scale": scale, "auc": round(float(a), 4),
                      "caught@10%clean": round(float((res[boxed & obj] > thr).mean()), 3),
                      "s": round(time.time() - t0, 1)}), flush=True)
