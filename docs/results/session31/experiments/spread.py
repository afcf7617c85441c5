"""Prototype (host side, through optimize's callback): distrust spread in image space. After each
step up to UNTIL (fraction of the run), each view's log-variance map s is raised to a filtered
copy of itself, s <- max(s, F(s)), F = a box mean of K px (MODE=mean) or a grey dilation of K px
(MODE=max), over the covered pixels. A hallucinated box's pixels that sample texels several views
see are flagged by the uncertainty; those over texels that one clean and one boxed view share are
not (the texture followed the box early, and the clean pixel looks like the outlier; torus_split.py).
The spread hands the resolvable part's distrust to the whole box. The standard corruption, quick
size, multiphase with the defaults, train PSNR.
With CLEAN=1 the targets are the clean renders (what the spread costs where nothing is wrong).
usage: MODE=mean|max|off K=9 UNTIL=0.5 [CLEAN=1] python3 spread.py ASSET|default SEED [SEED ...]"""
import json, os, sys

import numpy as np
from scipy import ndimage

from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

asset, seeds = sys.argv[1], [int(s) for s in sys.argv[2:]]
mode, k, until = os.environ.get("MODE", "off"), int(os.environ.get("K", "9")), float(os.environ.get("UNTIL", "0.5"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
V, H, W = len(case.train), case.train.height, case.train.width
for seed in seeds:
    targets, masks, disp = bq._standard_corruption(case, seed)
    if os.environ.get("CLEAN"):
        targets, masks = case.targets, case.masks
    cfg = preset("multiphase", maps=("base_color",), log_every=400)
    covered = case.renderer.uv_map(case.train).material.numpy().reshape(V, H, W) >= 0

    def spread(step, state):
        if mode == "off" or step >= until * cfg.steps:
            return
        s = state["uncertainty"]
        host = s.numpy().reshape(-1, H, W)
        n = host.shape[0]
        cov = covered[:n] if n == V else np.ones_like(host, bool)
        out = host.copy()
        for v in range(n):
            if mode == "mean":
                num = ndimage.uniform_filter(np.where(cov[v], host[v], 0.0), k)
                den = ndimage.uniform_filter(cov[v].astype(np.float64), k)
                f = np.where(den > 0, num / np.maximum(den, 1e-9), host[v])
            else:
                f = ndimage.grey_dilation(np.where(cov[v], host[v], -np.inf), size=(k, k))
            out[v] = np.where(cov[v], np.maximum(host[v], f), host[v])
        s.assign(out.reshape(-1).astype(np.float32))

    res = optimize(case.renderer, case.train, targets, masks, cfg, textures=case.start_textures, callback=spread)
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"asset": asset[-12:], "seed": seed, "mode": mode, "k": k, "until": until,
                      "clean": bool(os.environ.get("CLEAN")), "train": round(ev["train_psnr_masked"], 3), "heldout": round(ev["heldout_psnr_masked"], 3),
                      "filled": res.untrusted_texels}), flush=True)
