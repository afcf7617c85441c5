"""One quick-size fit, one JSON line (session 35): multiphase with OVERRIDES (a JSON dict in the
environment) on
  hal ASSET MODE FRACTION VIEWS  session 28's cases.py hallucination targets (box|paste)
  std ASSET DRAW                 the standard corruption (bench_quality._standard_corruption)
  clean ASSET                    clean targets
Train / held-out masked PSNR, the texels untrusted_fill filled, seconds."""
import json, os, sys, time
from dataclasses import replace
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from warptex.config import preset
from warptex.optimize import optimize

job, asset = sys.argv[1], sys.argv[2]
over = json.loads(os.environ.get("OVERRIDES", "{}"))
method = os.environ.get("METHOD", "multiphase")
size = bq.QUALITY_SIZES["quick"]
if job == "hal":
    size = replace(size, views=int(sys.argv[5]))
case = bq.quality_case(None if asset == "default" else asset, size, "cpu")


def run(targets, masks):
    t0 = time.time()
    cfg = preset(method, maps=("base_color",), **{**case.corruption.get("overrides", {}), **over})
    res = optimize(case.renderer, case.train, targets, masks, cfg, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    return {"train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
            "filled": res.untrusted_texels, "s": round(time.time() - t0, 1)}


head = {"job": job, "asset": asset[-12:], "method": method, "over": over}
if job == "hal":
    mode, f = sys.argv[3], float(sys.argv[4])
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    print(json.dumps({**head, "mode": mode, "fraction": f, "views": size.views, **run(tgt, case.masks)}), flush=True)
elif job == "std":
    seed = int(sys.argv[3])
    std, msk, _ = bq._standard_corruption(case, seed)
    print(json.dumps({**head, "draw": seed, **run(std, msk)}), flush=True)
elif job == "clean":
    print(json.dumps({**head, **run(case.clean_train[..., :3], case.masks)}), flush=True)
