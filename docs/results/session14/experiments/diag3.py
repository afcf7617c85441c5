import os, sys, numpy as np
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "sup.py")).read().split("exec(open")[0])
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from warptex.optimize import optimize
from warptex.config import preset
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy()
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, "box", np.random.default_rng([0, v, 3]))
cfg = preset("multiphase", maps=("base_color",), log_every=50, **case.corruption.get("overrides", {}))
res = optimize(case.renderer, case.train, tgt, case.masks, cfg, textures=case.true_textures if os.environ.get("TRUE") else case.start_textures)
a = res.textures.image("base_color", 0); b = case.true_textures.image("base_color", 0)
te = ((a - b) ** 2).sum(-1).reshape(-1)
sup = state["sup"]; w0 = state["w0"]
print(te.shape, sup.shape)
seen = w0 > 1e-2
tot = te[seen].sum()
for lo, hi in [(0, 0.02), (0.02, 0.05), (0.05, 0.1), (0.1, 0.3), (0.3, 0.6), (0.6, 1.01)]:
    m = seen & (sup >= lo) & (sup < hi)
    print(f"support [{lo},{hi}): texels {m.mean():.3f} share of SE {te[m].sum()/tot:.3f} mean err {te[m].mean() if m.any() else 0:.4f}")
np.savez("/tmp/diag3.npz", te=te, sup=sup, w0=w0)
