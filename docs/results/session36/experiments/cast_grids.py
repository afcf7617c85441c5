"""Session 36: do a view's grids drift where its colours are cast? Quick size, the standard
corruption (draw DRAW) with a third of the views cast by KIND (or none), multiphase defaults with
OVERRIDES (JSON). Per view class (cast / uncast): the grids' recovery of the known displacement,
1 - rms(G - u) / rms(u), and the train PSNR of the fit. usage: cast_grids.py ASSET KIND DRAW"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.reference.deformation import upsample_grid_dense

asset, kind, draw = sys.argv[1], sys.argv[2], int(sys.argv[3])
over = json.loads(os.environ.get("OVERRIDES", "{}"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
std, msk, disp = bq._standard_corruption(case, draw)
tgt = std if kind == "none" else bq._cast_views(std, kind)
res = optimize(case.renderer, case.train, tgt, msk, preset("multiphase", maps=("base_color",), **over),
               textures=case.start_textures)
ev = bq._metrics(case, res.textures)
V, H, W = msk.shape
field = upsample_grid_dense(res.grids, H, W)
on = case.clean_train[..., 3] > 0.5
cast = np.zeros(V, bool); cast[1::3] = True
out = {"asset": asset[-12:], "kind": kind, "draw": draw, "over": over, "train": round(ev["train_psnr_masked"], 3)}
for name, which in (("cast", cast), ("uncast", ~cast)):
    f, u, o = field[which], disp[which], on[which]
    out[f"recovery_{name}"] = round(float(1 - np.sqrt(((f[o] - u[o]) ** 2).sum(-1).mean()) / np.sqrt((u[o] ** 2).sum(-1).mean())), 3)
    out[f"grid_rms_{name}"] = round(float(np.sqrt((f[o] ** 2).sum(-1).mean())), 3)
print(json.dumps(out), flush=True)
