"""Views per seen texel at the quick size (12 x 128^2, a 256^2 map): does the torus, the one
asset whose defaults miss point 1 there, have fewer views per texel than the others? (No: the
vase has fewer and its defaults are the best.) Nearest-texel count from the uv map, level 0.
usage: python3 vpt.py ASSET|default [ASSET ...]"""
import sys, numpy as np
from warptex import bench_quality as bq
for a in sys.argv[1:]:
    case = bq.quality_case(None if a=="default" else a, bq.QUALITY_SIZES["quick"], "cpu")
    uvm = case.renderer.uv_map(case.train)
    mat = uvm.material.numpy().reshape(uvm.views, -1); uv = uvm.uv.numpy().reshape(uvm.views, -1, 2)
    T = 256; cnt = {}
    for v in range(uvm.views):
        on = mat[v] >= 0
        u = np.clip((uv[v][on] % 1.0) * T, 0, T-1).astype(int)
        key = mat[v][on] * T * T + u[:, 1] * T + u[:, 0]
        ks = np.unique(key)
        for k in ks: cnt[k] = cnt.get(k, 0) + 1
    c = np.array(list(cnt.values())); px = (mat >= 0).sum()
    print(a, "seen texels", len(c), "mean views/texel %.2f" % c.mean(), "median", np.median(c), "share 1 view %.2f" % (c==1).mean(), "px/texel %.2f" % (px/len(c)), flush=True)
