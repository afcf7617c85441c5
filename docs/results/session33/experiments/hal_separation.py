"""Session 33 diagnostic: at 50% boxes (hal_oracle.py's case), how well the uncertainty tells the
boxed pixels from the clean ones, over a run: multiphase with the defaults stopped after STEPS
(several runs, one per entry), the AUC of the log-variance s (boxed pixels should have the
larger s) over covered object pixels, and the render's mean squared error against the clean
renders on boxed and on clean pixels. usage: hal_separation.py ASSET STEPS[,STEPS...]"""
import json, os, sys
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hal_case import half_boxed  # noqa: E402
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset, steps = sys.argv[1], [int(s) for s in sys.argv[2].split(",")]
case, tgt, boxed, obj = half_boxed(asset, 12)


def auc(pos, neg):
    """P(a boxed pixel's s > a clean pixel's s), by ranks."""
    allv = np.concatenate([pos, neg])
    ranks = allv.argsort().argsort() + 1.0
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


for n in steps:
    # The schedule is a fraction of the run: a shorter run is a whole run of n steps, not a stop.
    res = optimize(case.renderer, case.train, tgt, case.masks, preset("multiphase", maps=("base_color",), steps=n),
                   textures=case.start_textures)
    s = res.uncertainty
    img = case.renderer.render_numpy(case.train, res.textures)[..., :3]
    err = ((img - case.clean_train[..., :3]) ** 2).sum(-1)
    print(json.dumps({"asset": asset[-12:], "steps": n, "auc_s": round(auc(s[obj & boxed], s[obj & ~boxed]), 3),
                      "mse_boxed": float(err[obj & boxed].mean()), "mse_clean": float(err[obj & ~boxed].mean()),
                      "train": round(bq._metrics(case, res.textures)["train_psnr_masked"], 3)}), flush=True)
