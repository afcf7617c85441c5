import sys, numpy as np, os
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from warptex.config import preset
from warptex.optimize import optimize
asset = None if sys.argv[1] == "default" else sys.argv[1]
f = float(sys.argv[2])
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy(); boxm = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], boxm[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, "box", np.random.default_rng([0, v, 3]))
np.save("/tmp/exp/boxm.npy", boxm)
uvm = case.renderer.uv_map(case.train)
V, H, W = tgt.shape[:3]
mat = uvm.material.numpy().reshape(V, H, W); uv = uvm.uv.numpy().reshape(V, H, W, 2)
truth = case.true_textures.image("base_color", 0); th, tw = truth.shape[:2]
def texel_counts(sel):
    u = uv[sel]; x = np.clip((u[:, 0] % 1) * tw, 0, tw - 1).astype(int); y = np.clip((u[:, 1] % 1) * th, 0, th - 1).astype(int)
    c = np.zeros((th, tw)); np.add.at(c, (y, x), 1); return c
obj = mat >= 0
clean_c = texel_counts(obj & ~boxm); box_c = texel_counts(obj & boxm)
cls = {"clean-seen": clean_c > 0, "box-only": (clean_c == 0) & (box_c > 0)}
print({k: round(float(v.mean()), 4) for k, v in cls.items()})
def report(name, tex):
    a = tex.image("base_color", 0)
    r = bq._metrics(case, tex)
    out = [f"{name}: train {r['train_psnr_masked']:.2f} tex {r['texture_psnr']:.2f}"]
    for k, m in cls.items():
        e = np.sqrt(((a - truth)[m] ** 2).mean()); out.append(f"{k} rms {e:.4f}")
    print("  ".join(out), flush=True)
for method, masks in ((("multiphase", None),) if os.environ.get("ONLYMP") else (("multiphase", None), ("plain", (~boxm).astype(np.float32) * case.clean_train[..., 3])) if not os.environ.get("BP") else ()):
    cfg = preset(method, maps=("base_color",), log_every=50, **case.corruption.get("overrides", {}))
    res = optimize(case.renderer, case.train, tgt, masks if masks is not None else case.masks, cfg, textures=case.start_textures)
    report(method + (" masked" if masks is not None else ""), res.textures)
if os.environ.get("BP"):
    from warptex.initialization import initial_textures
    start = initial_textures(case.renderer, case.train, tgt, case.masks, method="backproject", start=case.start_textures)
    report("backproject start", start)
    cfg = preset("multiphase", maps=("base_color",), log_every=50, **case.corruption.get("overrides", {}))
    res = optimize(case.renderer, case.train, tgt, case.masks, cfg, textures=start)
    report("multiphase from backproject", res.textures)
