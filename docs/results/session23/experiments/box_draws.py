"""The hallucinate suite's boxes on other draws: multiphase, quick size, train PSNR (masked), for
colour_init identity and overlap.  usage: box_draws.py ASSET INIT PERCENT SEED...
(the suite's own draw is seed 3: rng [0, view, 3])"""
import json, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.failures import hallucinate
from warptex.optimize import optimize

asset, init, percent, seeds = sys.argv[1], sys.argv[2], int(sys.argv[3]), [int(x) for x in sys.argv[4:]]
import os
extra = json.loads(os.environ.get("OVERRIDES", "{}"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
for seed in seeds:
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], percent / 100, "box", np.random.default_rng([0, v, seed]))
    t0 = time.time()
    res = optimize(case.renderer, case.train, tgt, case.masks,
                   preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), "colour_init": init, **extra}),
                   textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"asset": asset[-10:], "init": init, **extra, "box": percent, "seed": seed, "train": round(ev["train_psnr_masked"], 3),
                      "heldout": round(ev["heldout_psnr_masked"], 3), "s": round(time.time() - t0, 1)}), flush=True)
