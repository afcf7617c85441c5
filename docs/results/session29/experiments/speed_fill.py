"""The speed suite's workload (warptex/bench.py suite_speed: multiphase, `standard`, the degraded
start, the bench size's rates) with untrusted_fill at its default and off, one fresh run each, at
SIZE: train PSNR, texels filled per map, wall time, the fill's own time (profile=True).
usage: [RATES=paper] [SIZE=k=v,...] [AGREE=A] [PULL=P] [OVERRIDES=JSON] speed_fill.py DEVICE SIZE [FILL ...]   (FILL: untrusted_fill values; default 0.25 0)"""
import json, os, sys, time
from dataclasses import replace
import numpy as np
from warptex import bench
from warptex.optimize import optimize

device, size_name = sys.argv[1], sys.argv[2]
fills = [float(x) for x in sys.argv[3:]] or [0.25, 0.0]
size = bench.SIZES[size_name]
if os.environ.get("SIZE"):  # e.g. "texture=1024,views=12,resolution=256": another size of that workload
    size = replace(size, **{k: int(v) for k, v in (kv.split("=") for kv in os.environ["SIZE"].split(","))})
if os.environ.get("RATES") == "paper":  # the paper size's rates at this size (its unconverged regime)
    p = bench.SIZES["paper"]
    size = replace(size, texture_lr=p.texture_lr, grid_lr=p.grid_lr, uncertainty_lr=p.uncertainty_lr,
                   lr_decay=p.lr_decay, steps=p.steps)
renderer, case = bench.make(size, device)
config = bench._speed_config(size)
optimize(renderer, case.train, case.targets, case.masks, replace(config, steps=2, untrusted_fill=0.0),
         textures=case.start_textures)
for fill in fills:
    for profile in (False, True) if os.environ.get("PROFILE", "1") == "1" else (False,):
        t0 = time.perf_counter()
        res = optimize(renderer, case.train, case.targets, case.masks,
                       replace(config, untrusted_fill=fill, untrusted_agreement=float(os.environ.get("AGREE", "1")),
                               **({"untrusted_pull": float(os.environ["PULL"])} if "PULL" in os.environ else {}),
                               **json.loads(os.environ.get("OVERRIDES", "{}"))),
                       textures=case.start_textures, profile=profile)
        wall = time.perf_counter() - t0
        ev = bench.evaluate(case, res.textures, with_flip=False)
        print(json.dumps({"size": size_name, "fill": fill, "profile": profile, "wall_s": round(wall, 2),
                          "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                          "filled": res.untrusted_texels, "untrusted_s": round(res.timings.get("untrusted", 0.0), 3),
                          "pull": os.environ.get("PULL", "default"), "ov": os.environ.get("OVERRIDES", ""), "texels": int(case.start_textures["base_color"].size // 3)}), flush=True)
