import sys, json, time, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics
from warptex.failures import hallucinate
from warptex.initialization import initial_textures, BackprojectConfig
asset = sys.argv[1] if sys.argv[1] != "default" else None
frac = float(sys.argv[2]); bpc = json.loads(sys.argv[3])
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy(); painted = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], painted[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], frac, "box", np.random.default_rng([0, v, 3]))
base = case.masks if case.masks is not None else case.clean_train[..., 3]
for name, t, m in (("clean", case.clean_train[..., :3], case.masks), ("boxed", tgt, case.masks), ("oracle", tgt, (base * ~painted).astype(np.float32))):
    st = initial_textures(case.renderer, case.train, t, m, "backproject", case.start_textures, BackprojectConfig(**bpc))
    r = _metrics(case, st)
    print(name, bpc, "train %.2f held %.2f" % (r["train_psnr_masked"], r["heldout_psnr_masked"]), flush=True)
