"""Quick-size multiphase on the standard corruption: full-precision train PSNR and a hash of the result maps."""
import hashlib, json, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
asset, draw = sys.argv[1], int(sys.argv[2])
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
tg, ms, _ = bq._standard_corruption(case, draw)
t0 = time.time()
res = optimize(case.renderer, case.train, tg, ms, preset("multiphase", maps=("base_color",)), textures=case.start_textures)
ev = bq._metrics(case, res.textures)
h = hashlib.sha1(np.ascontiguousarray(np.asarray(res.textures.maps["base_color"] if hasattr(res.textures, "maps") else res.textures["base_color"], np.float32)).tobytes()).hexdigest()[:16]
print(json.dumps({"asset": asset[-10:], "draw": draw, "train": ev["train_psnr_masked"], "hash": h, "filled": res.untrusted_texels, "s": round(time.time() - t0, 1)}))
