"""Does the untrusted fill take texels the views cannot resolve? Multiphase on the standard
corruption with 12 views of 128^2 and a larger map than the quick size's 256^2, without the fill
and with it: train / held-out PSNR, texture PSNR inside the UV islands (against the true map),
and the texels filled. usage: map_size.py TEXTURE DRAW ASSET"""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../session27/experiments"))
from halves import corrupted  # noqa: E402

texture, seed, asset = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
case = bq.quality_case(None if asset == "default" else asset, bq.QualitySize(texture, 12, 128, 4), "cpu")
c = corrupted(case, seed, "both")
for fill in (0.0, 0.25):
    t0 = time.time()
    res = optimize(case.renderer, case.train, c.corrupted, c.masks,
                   preset("multiphase", maps=("base_color",), untrusted_fill=fill), textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"asset": asset[-12:], "texture": texture, "draw": seed, "fill": fill,
                      "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                      "texture_psnr": round(ev["texture_psnr"], 3), "filled": res.untrusted_texels,
                      "s": round(time.time() - t0, 1)}), flush=True)
