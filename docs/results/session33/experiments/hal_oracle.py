"""How far point 4's 50% boxes could go (session 33): the quick-size hallucination case of
session 28's cases.py (12 views, half of each view's object in boxes, the same seeds), fitted by
plain and multiphase with the defaults, and by plain with the boxed pixels masked out (the
oracle: what a perfect detector of the boxes would leave). With env OVERRIDES (JSON) only
multiphase runs, with them.
usage: [OVERRIDES=JSON] hal_oracle.py ASSET [VIEWS]"""
import json, os, sys
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hal_case import half_boxed  # noqa: E402
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset = sys.argv[1]
case, tgt, boxed, obj = half_boxed(asset, int(sys.argv[2]) if len(sys.argv) > 2 else 12)
oracle_masks = (case.masks if case.masks is not None else case.clean_train[..., 3]) * ~boxed
ov = json.loads(os.environ.get("OVERRIDES", "{}"))
runs = (("plain", "plain", case.masks), ("multiphase", "multiphase", case.masks),
        ("plain, boxes masked out (oracle)", "plain", oracle_masks))
for label, method, masks in (runs[1:2] if ov else runs):
    cfg = preset(method, maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
    res = optimize(case.renderer, case.train, tgt, masks, cfg, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"asset": asset[-12:], "views": len(case.clean_train), "run": label, "ov": ov, "train": round(ev["train_psnr_masked"], 3),
                      "heldout": round(ev["heldout_psnr_masked"], 3)}), flush=True)
