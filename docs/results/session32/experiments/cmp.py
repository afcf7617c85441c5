"""Multiphase on the standard corruption at a size (bench_quality.QUALITY_SIZES): for each asset
the case is built once, then each draw is fitted with each override set (JSON list in env
CONFIGS, default '[{}]' = the defaults); one JSON row per fit: train / held-out / texture PSNR,
texels filled, fit seconds. Session 29's paper_std.py with several configs per case.
usage: CONFIGS='[{}, {"lr_decay": 0.02}]' cmp.py DEVICE SIZE SEED[,SEED...] ASSET...  ("default" = the bundled asset)"""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

device, size, seeds, assets = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split(",")], sys.argv[4:]
configs = json.loads(os.environ.get("CONFIGS", "[{}]"))
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in seeds:
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        for ov in configs:
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
            t0 = time.time()
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
            s = time.time() - t0
            ev = bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, "ov": ov,
                              "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                              "texture": round(ev.get("texture_psnr", float("nan")), 3),
                              "filled": res.untrusted_texels, "fit_s": round(s, 1)}), flush=True)
