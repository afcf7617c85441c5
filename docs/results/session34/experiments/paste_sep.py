"""Session 34 diagnostic: with half of each of 12 views in pasted texture (cases.py hal ASSET
paste 0.5 12), how well the run's uncertainty tells the pasted pixels from the clean ones: the
AUC of the log-variance s at the end (pasted pixels should have the larger s) over covered object
pixels, and the render's mean squared error against the clean renders on both.
With env OVERRIDES (JSON) multiphase runs with them.
usage: [OVERRIDES=JSON] paste_sep.py ASSET [MODE]"""
import json, os, sys
from dataclasses import replace
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.failures import hallucinate
from warptex.optimize import optimize

asset = sys.argv[1]
mode = sys.argv[2] if len(sys.argv) > 2 else "paste"
case = bq.quality_case(None if asset == "default" else asset, replace(bq.QUALITY_SIZES["quick"], views=12), "cpu")
tgt = case.clean_train[..., :3].copy()
painted = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], painted[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, mode, np.random.default_rng([0, v, 3]))
obj = case.clean_train[..., 3] > 0.5
# Pasted pixels that happen to match the truth are not outliers: count those off by more than 0.05.
off = np.abs(tgt - case.clean_train[..., :3]).max(-1) > 0.05
ov = json.loads(os.environ.get("OVERRIDES", "{}"))
res = optimize(case.renderer, case.train, tgt, case.masks, preset("multiphase", maps=("base_color",), **ov),
               textures=case.start_textures)
s = res.uncertainty
img = case.renderer.render_numpy(case.train, res.textures)[..., :3]
err = ((img - case.clean_train[..., :3]) ** 2).sum(-1)
pos, neg = s[obj & painted & off], s[obj & ~painted]
ranks = np.concatenate([pos, neg]).argsort().argsort() + 1.0
auc = float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))
print(json.dumps({"asset": asset[-12:], "mode": mode, "ov": ov, "auc_s": round(auc, 3),
                  "painted_off_share": round(float((painted & off)[obj].mean()), 3),
                  "mse_painted": float(err[obj & painted].mean()), "mse_clean": float(err[obj & ~painted].mean()),
                  "train": round(bq._metrics(case, res.textures)["train_psnr_masked"], 3)}), flush=True)
