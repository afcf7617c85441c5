"""The overlap gains re-estimated against a consensus of the views corrected by the last round's
gains (rounds 1 = session 21's estimator): cast views' error against the casts' exact inverses
(exposure, white balance: diagonal casts) and the largest |log gain| of the views without a cast.
usage: gains_rounds.py ASSET"""
import importlib, sys
import numpy as np
O = importlib.import_module("warptex.optimize")
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.colour_overlap import cell_colours
from warptex.colour import _IDENTITY, median_gauge
from warptex.failures import colour_shift

class Captured(Exception):
    pass
holder = {}
def capture(*a, **k):
    holder["args"] = a
    raise Captured
O.overlap_maps = capture

def gains_rounds(colours, rounds, min_views=3, min_cells=8, floor=1e-4):
    V = colours.shape[0]
    seen = np.isfinite(colours).all(-1)
    shared = seen.sum(0) >= min_views
    own = colours[:, shared]
    gains = np.ones((V, 3))
    for _ in range(rounds):
        corrected = np.where(seen[:, shared, None], own * gains[:, None], np.nan)
        consensus = np.nanmedian(corrected, 0)
        ok = seen[:, shared] & (own > floor).all(-1) & (consensus > floor).all(-1)[None]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(ok[..., None], np.log(consensus)[None] - np.log(own), np.nan)
        enough = ok.sum(1) >= min_cells
        new = np.ones((V, 3))
        new[enough] = np.exp(np.nanmedian(ratio[enough], 1))
        gains = new
    maps = np.repeat(_IDENTITY[None], V, 0)
    maps[:, np.arange(3), np.arange(3)] = gains
    return np.log(np.stack([np.diag(m[:, :3]) for m in median_gauge(maps)]))

asset = None if sys.argv[1] == "default" else sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
clean = case.clean_train[..., :3]
V = len(clean)
for name in ("clean", "std0", "std1", "std2"):
    base, msk = (clean, case.masks) if name == "clean" else bq._standard_corruption(case, int(name[3:]))[:2]
    for kind in ("none", "exposure", "white_balance", "hue"):
        tgt = base if kind == "none" else bq._cast_views(base, kind)
        config = preset("multiphase", maps=("base_color",), colour_init="overlap", **case.corruption.get("overrides", {}))
        try:
            O.optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
        except Captured:
            pass
        uv, material, valid, target, materials, cells = holder["args"]
        colours = cell_colours(uv, material, valid, target, cells, materials)
        truth = np.zeros((V, 3))
        if kind != "none":
            for v in range(1, V, 3):
                _, m = colour_shift(np.ones((1, 1, 3), np.float32), kind, np.random.default_rng([0, v, 5]))
                truth[v] = np.log(np.diag(np.linalg.inv(m))) if kind != "hue" else 0
        cast = np.zeros(V, bool)
        if kind != "none":
            cast[1::3] = True
        out = []
        for rounds in (1, 2, 3):
            g = gains_rounds(colours, rounds)
            err = np.abs(g - truth)[cast].max() if kind in ("exposure", "white_balance") else float("nan")
            out.append(f"r{rounds}: cast err {err:.3f} uncast {np.abs(g[~cast]).max():.4f}")
        print(f"{name:6s} {kind:14s}", " | ".join(out), flush=True)
