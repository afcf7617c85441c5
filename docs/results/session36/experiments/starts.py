"""One quick-size fit from a chosen start under the standard corruption, one JSON line (session 36):
  starts.py ASSET START DRAW   START: asset | flat | backproject
multiphase with OVERRIDES (a JSON dict in the environment); train / held-out masked PSNR, train SSIM,
texture PSNR of the result and of the start."""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.initialization import initial_textures
from warptex.optimize import optimize

asset, start_name, draw = sys.argv[1], sys.argv[2], int(sys.argv[3])
over = json.loads(os.environ.get("OVERRIDES", "{}"))
method = os.environ.get("METHOD", "multiphase")
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
targets, masks, disp = bq._standard_corruption(case, draw)
start = initial_textures(case.renderer, case.train, targets, masks, method=start_name, start=case.true_textures)
s0 = bq._metrics(case, start)
t0 = time.time()
cfg = preset(method, maps=("base_color",), **{**case.corruption.get("overrides", {}), **over})
res = optimize(case.renderer, case.train, targets, masks, cfg, textures=start)
ev = bq._metrics(case, res.textures)
r = lambda x: None if x is None else round(float(x), 3)
print(json.dumps({"asset": asset[-12:], "start": start_name, "draw": draw, "method": method, "over": over,
                  "train": r(ev["train_psnr_masked"]), "heldout": r(ev["heldout_psnr_masked"]),
                  "ssim": r(ev["train_ssim_masked"]), "tex": r(ev["texture_psnr"]),
                  "start_train": r(s0["train_psnr_masked"]), "start_ssim": r(s0["train_ssim_masked"]),
                  "s": round(time.time() - t0, 1)}), flush=True)
