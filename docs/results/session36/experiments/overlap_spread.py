"""Session 36: what the overlap start (colour_overlap.overlap_gains) sees in cast views, quick size.
Per asset and cast kind: every cast view's gains, and the spread (median absolute deviation) of
its cells' log ratios per channel, with and without the target's clipped pixels; the uncast views'
largest spread for comparison. usage: overlap_spread.py ASSET KIND"""
import sys
import numpy as np
from warptex import bench_quality as bq
from warptex import colour_overlap as co
from warptex.failures import colour_shift

asset, kind = sys.argv[1], sys.argv[2]
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
targets = bq._cast_views(case.clean_train[..., :3], kind)
V, H, W = targets.shape[:3]
uvm = case.renderer.uv_map(case.train)
uv = uvm.uv.numpy().reshape(V, -1, 2)
material = uvm.material.numpy().reshape(V, -1)
coverage = uvm.coverage.numpy().reshape(V, -1)
mask = case.masks.reshape(V, -1)
t = targets.reshape(V, -1, 3)
clipped = ((t <= 3e-4) | (t >= 0.999)).any(-1)
cells = co.cells_for(H, W)
for label, valid in (("all pixels", (coverage > 0.5) & (mask > 0.5)),
                     ("unclipped", (coverage > 0.5) & (mask > 0.5) & ~clipped)):
    colours = co.cell_colours(uv, material, valid, t, cells, int(material.max()) + 1)
    gains = co.overlap_gains(colours)
    seen = np.isfinite(colours).all(-1)
    shared = seen.sum(0) >= 3
    cons = co.nanmedian(np.where(seen[..., None], colours, np.nan)[:, shared], 0)
    own = colours[:, shared]
    ok = seen[:, shared] & (own > 1e-4).all(-1) & (cons > 1e-4).all(-1)[None]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(ok[..., None], np.log(cons)[None] - np.log(own), np.nan)
    mad = co.nanmedian(np.abs(ratio - co.nanmedian(ratio, 1)[:, None]), 1)  # [V,3]
    cast = np.zeros(V, bool); cast[1::3] = True
    print(f"{asset[-12:]} {kind} {label}: clipped share of cast views' pixels {clipped[cast].mean():.2f}")
    for v in np.nonzero(cast)[0]:
        print(f"  view {v:2d} gains {np.round(gains[v], 3)} spread {np.round(mad[v], 3)}")
    print(f"  uncast views: gains in [{gains[~cast].min():.3f}, {gains[~cast].max():.3f}], largest spread {np.nanmax(mad[~cast]):.3f}")
