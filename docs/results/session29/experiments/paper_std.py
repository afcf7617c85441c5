"""Multiphase on the standard corruption at a size (bench_quality.QUALITY_SIZES), per asset and
draw, without the untrusted fill and with env OVERRIDES (JSON; default the fill at 0.25 with the
pull bound at 0.3): train / held-out PSNR (masked), texels filled, wall time of the fit.
usage: [BOTH=0] paper_std.py DEVICE SIZE SEED[,SEED...] ASSET...   (ASSET "default" = the bundled asset;
BOTH=0: the OVERRIDES run only)"""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

device, size, seeds, assets = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split(",")], sys.argv[4:]
fill = json.loads(os.environ.get("OVERRIDES", '{"untrusted_fill": 0.25, "untrusted_pull": 0.3}'))
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in seeds:
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        for ov in ([{"untrusted_fill": 0.0}] if os.environ.get("BOTH", "1") != "0" else []) + [fill]:
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
            t0 = time.time()
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
            s = time.time() - t0
            ev = bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, "ov": ov,
                              "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                              "filled": res.untrusted_texels, "fit_s": round(s, 1)}), flush=True)
