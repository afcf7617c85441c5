"""The course of one quick-size multiphase fit: train PSNR (masked, against the clean views) every
EVERY steps, read through the optimizer's callback. usage: course.py ASSET SEED 'overrides-json'"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset, seed, ov = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
every = int(os.environ.get("EVERY", "25"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
tgt, msk, _ = bq._standard_corruption(case, seed=seed)
config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
course = []


def callback(step, state):
    if step % every == every - 1:
        t = case.start_textures.copy()
        for n, p in state["params"].items():
            t.data[n] = p.numpy().copy()
        ev = bq._metrics(case, t)
        course.append((step + 1, round(ev["train_psnr_masked"], 2), round(ev["texture_psnr"], 2)))


res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures, callback=callback)
print(json.dumps({"asset": asset[-12:], "seed": seed, "ov": ov, "course": course}), flush=True)
