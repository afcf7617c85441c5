"""Multiphase (or env PRESET) with the defaults plus env OVERRIDES (JSON) at the quick size on the
standard corruption (CORRUPT=both), one of its halves or clean targets (none), per asset and draw:
train / held-out PSNR (masked) and the texels untrusted_fill filled.
usage: [SWEEP=LR/DECAY] CORRUPT=both|boxes|warp|none quick_std.py SEED[,SEED...] ASSET..."""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../session27/experiments"))
from halves import corrupted  # noqa: E402

seeds, assets = [int(s) for s in sys.argv[1].split(",")], sys.argv[2:]
kind = os.environ.get("CORRUPT", "both")
ov = json.loads(os.environ.get("OVERRIDES", "{}"))
if os.environ.get("SWEEP"):  # "LR/DECAY": one setting of bench_quality.suite_rates's sweep
    lr, decay = os.environ["SWEEP"].split("/")
    ov.update(texture_lr=float(lr), lr_decay=float(decay))
method = os.environ.get("PRESET", "multiphase")
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
    for seed in seeds if kind != "none" else seeds[:1]:
        c = corrupted(case, seed, kind)
        t0 = time.time()
        res = optimize(case.renderer, case.train, c.corrupted, c.masks, preset(method, maps=("base_color",), **ov),
                       textures=case.start_textures)
        ev = bq._metrics(case, res.textures)
        print(json.dumps({"asset": asset[-12:], "corrupt": kind, "preset": method, "draw": seed, "ov": ov,
                          "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                          "filled": res.untrusted_texels, "s": round(time.time() - t0, 1)}), flush=True)
