"""Single fits of the quick-size benchmark cases, one JSON line each, for running the suites' rows
in parallel (each process one job; docs/results/session28/experiments/s28.sh):
  hal ASSET MODE FRACTION VIEWS   plain and multiphase on bench_quality.suite_hallucinate's targets
                                  (mode box|paste, the same seeds), with VIEWS views of 128^2
  cast ASSET KIND                 multiphase on the standard corruption (draws 0-2) with a third of
                                  the views cast (bench_quality.suite_colour's second half)
Train / held-out PSNR (masked), the texels untrusted_fill filled, the tint where it is a cast."""
import json, sys, time
from dataclasses import replace
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from warptex.config import preset
from warptex.optimize import optimize

job, asset = sys.argv[1], sys.argv[2]
size = bq.QUALITY_SIZES["quick"]
if job == "hal":
    size = replace(size, views=int(sys.argv[5]))
case = bq.quality_case(None if asset == "default" else asset, size, "cpu")


def run(method, targets, masks, **extra):
    t0 = time.time()
    cfg = preset(method, maps=("base_color",), **{**case.corruption.get("overrides", {})})
    res = optimize(case.renderer, case.train, targets, masks, cfg, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    return {"train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
            "filled": res.untrusted_texels, "s": round(time.time() - t0, 1),
            **({"tint": round(float(bq.texture_tint(case, res.textures)), 4)} if extra.get("tint") else {})}


if job == "hal":
    mode, f = sys.argv[3], float(sys.argv[4])
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    for method in ("plain", "multiphase"):
        print(json.dumps({"job": "hal", "asset": asset[-12:], "mode": mode, "fraction": f, "views": size.views,
                          "method": method, **run(method, tgt, case.masks)}), flush=True)
elif job == "cast":
    kind = sys.argv[3]
    for seed in range(3):
        std, msk, _ = bq._standard_corruption(case, seed)
        print(json.dumps({"job": "cast", "asset": asset[-12:], "kind": kind, "draw": seed,
                          **run("multiphase", bq._cast_views(std, kind), msk, tint=True)}), flush=True)
