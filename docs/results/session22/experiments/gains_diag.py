"""The overlap start's per-view gains (colour_overlap.overlap_maps, as the optimizer computes them
inside optimize()) on every quick-size target set of the quality suites, without optimizing:
for each set, the largest |log gain| over the views without a cast, and the cast views' gains.
usage: gains_diag.py ASSET OUT.json   (ASSET: default | path)"""
import json, sys
import numpy as np
import importlib
O = importlib.import_module("warptex.optimize")
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.failures import hallucinate


class Captured(Exception):
    pass


holder = {}
_orig = O.overlap_maps
def capture(*a, **k):
    holder["maps"] = _orig(*a, **k)
    holder["stats"] = view_stats(*a)
    raise Captured


def view_stats(uv, material, valid, target, materials, cells, min_views=3, floor=1e-4):
    """Per view: shared cells, the spread (MAD) of its log ratios about their median, and the share
    of its shared cells within 0.05 of the median in every channel."""
    from warptex.colour_overlap import cell_colours
    colours = cell_colours(uv, material, valid, target, cells, materials)
    seen = np.isfinite(colours).all(-1)
    shared = seen.sum(0) >= min_views
    consensus = np.nanmedian(np.where(seen[..., None], colours, np.nan)[:, shared], 0)
    own = colours[:, shared]
    ok = seen[:, shared] & (own > floor).all(-1) & (consensus > floor).all(-1)[None]
    rows = []
    for v in range(len(colours)):
        r = np.log(consensus[ok[v]]) - np.log(own[v][ok[v]])
        if len(r) == 0:
            rows.append([0, 0.0, 0.0, int(seen[v].sum())]); continue
        med = np.median(r, 0)
        rows.append([int(len(r)), float(np.median(np.abs(r - med), 0).max()),
                     float((np.abs(r - med) < 0.05).all(1).mean()), int(seen[v].sum())])
    return rows
O.overlap_maps = capture

asset = None if sys.argv[1] == "default" else sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
clean = case.clean_train[..., :3]
sets = {"clean": (clean, case.masks)}
for s in range(3):
    t, m, _ = bq._standard_corruption(case, s)
    sets[f"std{s}"] = (t, m)
for px in (2, 4, 8):
    c = corrupt_views(clean, case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0,
                                                                        box_count_range=(0, 0)))
    sets[f"elastic{px}"] = (c.corrupted, c.masks)
    sets[f"rigid{px}"] = bq.rendered_shift(case, px)[:2]
    for k in ("zoom", "roll"):
        sets[f"{k}{px}"] = bq.rendered_framing(case, k, px)[:2]
for kind in ("erode", "dilate"):
    for px in (1, 2):
        sets[f"{kind}{px}"] = bq.matte_targets(case, kind, px)
for mode in ("box", "paste"):
    for f in (0.1, 0.3, 0.5):
        t = clean.copy()
        for v in range(len(t)):
            t[v], _ = hallucinate(t[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
        sets[f"{mode}{int(f * 100)}"] = (t, case.masks)
for kind in bq.CAST_KINDS:
    sets[f"clean+{kind}"] = (bq._cast_views(clean, kind), case.masks)
    for s in range(3):
        t, m = sets[f"std{s}"]
        sets[f"std{s}+{kind}"] = (bq._cast_views(t, kind), m)

V = len(clean)
cast = np.zeros(V, bool); cast[1::3] = True
out = {}
for name, (tgt, msk) in sets.items():
    config = preset("multiphase", maps=("base_color",), colour_init="overlap", **case.corruption.get("overrides", {}))
    try:
        O.optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
    except Captured:
        pass
    g = np.log(np.stack([np.diag(m[:, :3]) for m in holder["maps"]]))
    is_cast = cast if "+" in name else np.zeros(V, bool)
    unc = np.abs(g[~is_cast]).max()
    row = {"uncast_max_abs_log": float(unc), "per_view_log": np.round(g, 4).tolist(), "cast": is_cast.tolist(),
           "per_view_shared_mad_agree_seen": holder["stats"]}
    if is_cast.any():
        row["cast_min_max_abs_log"] = float(np.abs(g[is_cast]).max(1).min())
    out[name] = row
    print(f"{name:24s} uncast max |log g| {unc:.4f}" + (f"  cast views' min of max |log g| {row['cast_min_max_abs_log']:.3f}" if is_cast.any() else ""), flush=True)
json.dump(out, open(sys.argv[2], "w"), indent=1)
