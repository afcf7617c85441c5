"""Multiphase on the standard corruption at a given size, the colour maps started at the identity
and from the views' overlap (with its prior), per asset and draw: train / held-out PSNR (masked).
usage: std_sizes.py DEVICE SIZE DRAWS ASSET...   (ASSET "default" = the bundled asset)"""
import json, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

device, size, draws, assets = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in range(draws):
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        for init in ("identity", "overlap"):
            t0 = time.time()
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), "colour_init": init})
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
            ev = bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, "colour_init": init,
                              "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                              "s": round(time.time() - t0, 1)}), flush=True)
