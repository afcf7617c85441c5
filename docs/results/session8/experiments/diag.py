import sys, json, time, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, _metrics
from warptex.failures import hallucinate
from warptex import estimator as est
import poolpatch
from warptex.config import preset
from warptex.optimize import optimize
asset = sys.argv[1] if sys.argv[1] != "default" else None
frac = float(sys.argv[2]); start = sys.argv[3]; extra = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy(); painted = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], painted[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], frac, "box", np.random.default_rng([0, v, 3]))
obj = case.clean_train[..., 3] > 0.5
refs = []
orig = est.PixelLoss.set_reference
def rec(self, *a, **k):
    orig(self, *a, **k); refs.append(self.s_reference.numpy().copy())
est.PixelLoss.set_reference = rec
cfg = preset("multiphase", maps=("base_color",), log_every=50, **{**case.corruption.get("overrides", {}), **extra})
st = {"flat": case.start_textures, "true": case.true_textures}[start]
def cb(step, state):
    if step % 50 and step != 399: return
    s = state["uncertainty"].numpy().reshape(tgt.shape[:3])
    if not refs: print(step, "no ref"); return
    r = refs[-1][:, None, None]
    w = np.minimum(1, np.exp(r - s))
    print(f"step {step} ref(med over views) {np.median(np.exp(refs[-1])):.2e}  w_in {w[obj & ~painted].mean():.3f} w_box {w[obj & painted].mean():.3f}  sig2 in med {np.median(np.exp(s[obj&~painted])):.2e} box med {np.median(np.exp(s[obj&painted])):.2e}", flush=True)
res = optimize(case.renderer, case.train, tgt, case.masks, cfg, textures=st, callback=cb)
m = _metrics(case, res.textures); print("train %.2f held %.2f" % (m["train_psnr_masked"], m["heldout_psnr_masked"]))
print("phases", [(p.name, p.start, p.stop, p.texture, p.uncertainty, p.grid) for p in cfg.phases()])
