import sys, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QualitySize
from warptex.seams import texel_coverage
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    for nv in (12, 36):
        case = quality_case(asset, QualitySize(256, nv, 128, 1), "cpu")
        lay = case.true_textures.layouts["base_color"]
        per_view = np.stack([texel_coverage(case.renderer, case.train[[v]], lay, 0) > 0 for v in range(nv)])
        k = per_view.sum(0); k = k[k > 0]
        h = np.bincount(k, minlength=6)[1:] / k.size
        # P(at least 2 of k views clean, each clean with prob 0.5), averaged over texels
        from math import comb
        p2 = np.mean([1 - 0.5 ** kk - kk * 0.5 ** kk for kk in k])
        print(asset or "default", nv, "views/texel median", int(np.median(k)), "mean %.1f" % k.mean(),
              "share seen by 1,2,3,4,5+:", " ".join("%.2f" % x for x in list(h[:4]) + [h[4:].sum()]),
              "P(>=2 clean at 50%%) %.2f" % p2, flush=True)
