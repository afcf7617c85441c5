"""Session 35: the clean-target half of bench_quality.suite_colour, multiphase rows only (the
no-maps and paper rows have no colour maps, so the hue maps cannot move them): one asset,
unshifted and a third of the views cast (hue, exposure, white balance, mixed). One JSON line
per fit: train / held-out masked PSNR and the tint.
usage: cleancast.py ASSET"""
import json, sys
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset = sys.argv[1]
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
for kind in (None,) + tuple(bq.CAST_KINDS):
    tgt = case.clean_train[..., :3] if kind is None else bq._cast_views(case.clean_train[..., :3], kind)
    config = preset("multiphase", maps=("base_color",), **case.corruption["overrides"])
    res = optimize(case.renderer, case.train, tgt, case.masks, config, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"asset": asset[-12:], "kind": kind or "unshifted", "train": round(ev["train_psnr_masked"], 2),
                      "heldout": round(ev["heldout_psnr_masked"], 2),
                      "tint": round(float(bq.texture_tint(case, res.textures)), 4)}), flush=True)
