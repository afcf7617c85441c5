"""Multiphase on the standard corruption from a back-projected start (the bench's `starts` suite's
start, with BackprojectConfig overrides) against the flat start: the start's and the result's
train PSNR (masked), per asset and draw, at a given size.
usage: robust_start.py DEVICE SIZE SEED[,SEED...] ASSET...   (ASSET "default" = the bundled asset)
env BP_LIST: JSON list of {"bp": {BackprojectConfig overrides} | null (flat start), "ov": {OptimizeConfig overrides}}."""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.initialization import BackprojectConfig, initial_textures
from warptex.optimize import optimize

device, size, seeds, assets = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split(",")], sys.argv[4:]
variants = json.loads(os.environ.get("BP_LIST", '[{"bp": null, "ov": {}}, {"bp": {}, "ov": {}}]'))
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in seeds:
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        cache = {}
        for var in variants:
            key = json.dumps(var["bp"], sort_keys=True)
            if key not in cache:
                if var["bp"] is None:
                    cache[key] = case.start_textures
                else:
                    cache[key] = initial_textures(case.renderer, case.train, tgt, msk, method="backproject",
                                                  start=case.true_textures, config=BackprojectConfig(**var["bp"]))
            start = cache[key]
            t0 = time.time()
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **var["ov"]})
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=start)
            ev0, ev = bq._metrics(case, start), bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, **var,
                              "start": round(ev0["train_psnr_masked"], 3), "train": round(ev["train_psnr_masked"], 3),
                              "heldout": round(ev["heldout_psnr_masked"], 3), "s": round(time.time() - t0, 1)}), flush=True)
