"""Session 33 diagnostic: at 50% boxes (hal_oracle.py's case), a second fit with the pixels the
first run's uncertainty distrusts masked out: multiphase with the defaults, then each view's
pixels whose log-variance s exceeds the view's Q-quantile of s by more than log(K) are dropped
from its mask, and plain refits from the flat start (and multiphase from the first result).
usage: hal_refit.py ASSET Q K"""
import json, os, sys
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hal_case import half_boxed  # noqa: E402
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset, q, k = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
case, tgt, boxed, obj = half_boxed(asset, 12)
first = optimize(case.renderer, case.train, tgt, case.masks, preset("multiphase", maps=("base_color",)),
                 textures=case.start_textures)
s = first.uncertainty
keep = np.ones_like(s, bool)
for v in range(len(s)):
    ref = np.quantile(s[v][obj[v]], q)
    keep[v] = s[v] <= ref + np.log(k)
base = case.masks if case.masks is not None else case.clean_train[..., 3]
masks = base * keep
row = {"asset": asset[-12:], "q": q, "k": k, "first": round(bq._metrics(case, first.textures)["train_psnr_masked"], 3),
       "dropped_boxed": round(float((~keep & obj & boxed).sum() / (obj & boxed).sum()), 3),
       "dropped_clean": round(float((~keep & obj & ~boxed).sum() / (obj & ~boxed).sum()), 3)}
refit = optimize(case.renderer, case.train, tgt, masks, preset("plain", maps=("base_color",)), textures=case.start_textures)
row["plain_refit"] = round(bq._metrics(case, refit.textures)["train_psnr_masked"], 3)
print(json.dumps(row), flush=True)
