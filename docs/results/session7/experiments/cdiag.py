import sys, json, time, numpy as np
import warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics, texture_tint
from warptex.failures import colour_shift
from warptex.config import preset
import total_patch
from warptex.optimize import optimize
asset = sys.argv[1] if sys.argv[1] != "default" else None
kind = sys.argv[2]
extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
V = len(case.train)
tgt = case.clean_train[..., :3].copy()
mats = {}
for i, v in enumerate(np.arange(V)[np.arange(V) % 3 == 1]):
    if kind == "clean": break
    k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
    tgt[v], m = colour_shift(tgt[v], k, np.random.default_rng([0, int(v), 5]))
    mats[int(v)] = m
config = preset(extra.pop("preset", "multiphase"), maps=("base_color",), log_every=50, **{**case.corruption.get("overrides", {}), **extra})
t0 = time.time()
res = optimize(case.renderer, case.train, tgt, case.masks, config, textures=case.start_textures)
met = _metrics(case, res.textures)
ct = res.colour_transforms
errs = []
for v in range(V):
    ideal = np.linalg.inv(mats[v]) if v in mats else np.eye(3)
    errs.append(np.abs(ct[v][:, :3] - ideal).max() if ct is not None else np.nan)
print(kind, extra, "train %.2f held %.2f tint %.4f" % (met["train_psnr_masked"], met["heldout_psnr_masked"], texture_tint(case, res.textures)),
      "maperr cast %.4f clean %.4f" % (max([errs[v] for v in mats] or [0]), max(errs[v] for v in range(V) if v not in mats)), "%.0fs" % (time.time() - t0), flush=True)
from warptex.seams import texel_coverage
lay = res.textures.layouts["base_color"]
cast_idx = np.array(sorted(mats)); clean_idx = np.array([v for v in range(V) if v not in mats])
cc = texel_coverage(case.renderer, case.train[clean_idx], lay, 0)
ck = texel_coverage(case.renderer, case.train[cast_idx], lay, 0) if len(cast_idx) else np.zeros_like(cc)
err = res.textures.image("base_color", 0) - case.true_textures.image("base_color", 0)
for name, sel in (("clean-seen", cc > 0), ("cast-only", (cc == 0) & (ck > 0)), ("unseen", (cc == 0) & (ck == 0))):
    e = err[sel]
    print(name, sel.sum(), "rms %.2e" % np.sqrt((e ** 2).mean()) if sel.any() else "")
