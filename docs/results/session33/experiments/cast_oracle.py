"""Where a colour cast's cost comes from (session 33). The quick-size cast case (a third of the
views, views 1, 4, 7, ..., cast as bench_quality._cast_views does, on the standard corruption,
draws 0-2), multiphase with the defaults, in one of these modes:
  default    the defaults (the maps start from the views' overlap)
  oracle     the maps start at the casts' exact inverses, then the default refits and prior
  held       the maps start at the exact inverses and are held there all run (prior 1e6, falling to 0 only at the end: 2.6e4 at the last refit)
  unshifted  no cast (the reference the cost is read against)
One JSON line per draw: train / held-out PSNR, the tint, and the maps' error against the exact
inverses at the start and at the end (the largest entry, over the cast and the uncast views).
usage: [OVERRIDES=JSON] cast_oracle.py ASSET KIND MODE [DRAWS]  (OVERRIDES: OptimizeConfig fields)"""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
import importlib
from warptex.config import preset
from warptex.failures import colour_shift
from warptex.optimize import optimize

asset, kind, mode = sys.argv[1:4]
draws = int(sys.argv[4]) if len(sys.argv) > 4 else 3
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
V = len(case.clean_train)
truth = np.repeat(np.eye(3, 4)[None], V, 0)
kinds = ("hue", "exposure", "white_balance")
for v in range(1, V, 3):  # the same draws as bench_quality._cast_views
    k = kinds[(v // 3) % 3] if kind == "mixed" else kind
    _, m = colour_shift(np.zeros((1, 1, 3), np.float32), k, np.random.default_rng([0, v, 5]))
    truth[v, :, :3] = np.linalg.inv(m.astype(np.float64))
cast = np.zeros(V, bool); cast[1::3] = True
started = {}
opt_module = importlib.import_module("warptex.optimize")  # the module, not the function the package exports
original = opt_module.overlap_maps


def patched(*a, **k):
    maps = original(*a, **k)
    started["overlap"] = np.asarray(maps, np.float64).reshape(V, 3, 4).copy()
    return truth.copy() if mode in ("oracle", "held") else maps


opt_module.overlap_maps = patched
extra = {"colour_prior": 1e6, "colour_prior_end": 1.0} if mode == "held" else {}
extra.update(json.loads(os.environ.get("OVERRIDES", "{}")))


def err(maps, which):
    return round(float(np.abs(maps[which] - truth[which]).max()), 4) if which.any() else None


for seed in range(draws):
    t0 = time.time()
    std, msk, _ = bq._standard_corruption(case, seed)
    tgt = std if mode == "unshifted" else bq._cast_views(std, kind)
    cfg = preset("multiphase", maps=("base_color",), **extra)
    res = optimize(case.renderer, case.train, tgt, msk, cfg, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    final = np.asarray(res.colour_transforms, np.float64)
    start = started.get("overlap")
    print(json.dumps({"asset": asset[-12:], "kind": kind, "mode": mode, "draw": seed, "ov": os.environ.get("OVERRIDES", ""),
                      "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                      "tint": round(float(bq.texture_tint(case, res.textures)), 4),
                      "overlap_err_cast": err(start, cast) if start is not None else None,
                      "overlap_err_uncast": err(start, ~cast) if start is not None else None,
                      "final_err_cast": err(final, cast), "final_err_uncast": err(final, ~cast),
                      "s": round(time.time() - t0, 1)}), flush=True)
