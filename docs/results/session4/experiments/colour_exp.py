import sys, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, texture_tint
from warptex.failures import colour_shift
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
V = len(case.train)
shifted = np.arange(V)[np.arange(V) % 3 == 1]
def tg(kind):
    tgt = case.clean_train[..., :3].copy()
    for i, v in enumerate(shifted):
        tgt[v], _ = colour_shift(tgt[v], kind, np.random.default_rng([0, int(v), 5]))
    return tgt
variants = {"shrink0": dict(colour_shrinkage=0.0), "shrink005": dict(colour_shrinkage=0.005), "shrink001": dict(colour_shrinkage=0.001), "every5": dict(colour_every=5), "start0.1": dict(colour_start=0.1)}
for kind in sys.argv[1].split(","):
    t = case.clean_train[..., :3].copy() if kind == "none" else tg(kind)
    for name in sys.argv[2:]:
        r = fit(case, "multiphase", t, **variants[name])
        print(kind, name, round(r["train_psnr_masked"], 2), round(r["heldout_psnr_masked"], 2), r.get("colour_map_deviation"), flush=True)
