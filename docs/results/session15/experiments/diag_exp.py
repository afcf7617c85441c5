"""Suzanne std + exposure: per-view colour maps vs the casts, and per-view error of the result."""
import os, sys, json, numpy as np
from warptex import bench_quality as bq
from warptex.failures import colour_shift
from warptex.config import preset
from warptex.optimize import optimize
asset = sys.argv[1]; kind = sys.argv[2] if len(sys.argv) > 2 else "exposure"
ov = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
std, msk, disp = bq._standard_corruption(case)
if os.environ.get("NOSTD"): std, msk = case.clean_train[..., :3].copy(), case.masks
tgt = std.copy(); mats = {}
for v in range(1, len(tgt), 3):
    if kind != "none": tgt[v], m = colour_shift(tgt[v], kind, np.random.default_rng([0, v, 5])); mats[v] = m
cfg = preset("multiphase", maps=("base_color",), log_every=50, **{**case.corruption.get("overrides", {}), **ov})
res = optimize(case.renderer, case.train, tgt, msk, cfg, textures=case.start_textures)
print("metrics", {k: round(v, 3) for k, v in bq._metrics(case, res.textures).items() if isinstance(v, float)})
ct = res.colour_transforms
ren = case.renderer.render_numpy(case.train, res.textures)
for v in range(len(tgt)):
    a = case.clean_train[v, ..., 3] > 0.5
    err = ren[v, ..., :3][a] - case.clean_train[v, ..., :3][a]
    gain = np.diag(mats[v]) if v in mats else np.ones(3)
    A = ct[v, :, :3]
    print(v, "cast", np.round(gain, 3), "A*cast diag", np.round(np.diag(A) * gain, 3), "offdiag", round(float(np.abs(A - np.diag(np.diag(A))).max()), 3),
          "c", np.round(ct[v, :, 3], 3), "view mse", f"{(err**2).mean():.2e}", "mean err", np.round(err.mean(0), 4))
from PIL import Image
srgb = lambda x: (np.clip(x, 0, 1) ** (1 / 2.2) * 255).astype(np.uint8)
rows = []
for v in range(len(tgt)):
    e = ((ren[v, ..., :3] - case.clean_train[v, ..., :3]) ** 2).sum(-1)
    heat = (np.stack([np.clip(np.sqrt(e) * 10, 0, 1)] * 3, -1) * 255).astype(np.uint8)
    rows.append(np.concatenate([srgb(tgt[v]), srgb(case.clean_train[v, ..., :3]), srgb(ren[v, ..., :3]), heat], 1))
Image.fromarray(np.concatenate(rows[:6], 0)).save(f"exp_{kind}_a.png")
Image.fromarray(np.concatenate(rows[6:], 0)).save(f"exp_{kind}_b.png")
