import sys, json, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics, _standard_corruption
from warptex.failures import colour_shift
from warptex.config import preset
from warptex.optimize import optimize
asset = sys.argv[1]; kind = sys.argv[2]; extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
V = len(case.train)
tgt, msk, disp = _standard_corruption(case)
mats = {}
for i, v in enumerate(np.arange(V)[np.arange(V) % 3 == 1]):
    k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
    tgt[v], mats[int(v)] = colour_shift(tgt[v], k, np.random.default_rng([0, int(v), 5]))
cfg = preset("multiphase", maps=("base_color",), log_every=50, **extra)
res = optimize(case.renderer, case.train, tgt, msk, cfg, textures=case.start_textures)
m = _metrics(case, res.textures)
print(kind, extra, "train %.2f held %.2f" % (m["train_psnr_masked"], m["heldout_psnr_masked"]))
for v in range(V):
    ideal = np.linalg.inv(mats[v]) if v in mats else np.eye(3)
    A = res.colour_transforms[v][:, :3]
    print(v, "cast" if v in mats else "    ", "diag", np.round(np.diag(A), 3), "ideal", np.round(np.diag(ideal), 3), "err %.3f" % np.abs(A - ideal).max())
