"""Multiphase on the standard corruption at a given size with the defaults and with the overrides
in env OVERRIDES (JSON), per asset and draw: train / held-out PSNR (masked).
usage: std_overrides.py DEVICE SIZE SEED[,SEED...] ASSET...   (ASSET "default" = the bundled asset)
env BOTH=0 runs the overrides only."""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

device, size, seeds, assets = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split(",")], sys.argv[4:]
overrides = json.loads(os.environ.get("OVERRIDES", "{}"))
variants = ([{}] if os.environ.get("BOTH", "1") != "0" else []) + [overrides]
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in seeds:
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        for ov in variants:
            t0 = time.time()
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
            ev = bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, "ov": ov,
                              "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                              "s": round(time.time() - t0, 1)}), flush=True)
