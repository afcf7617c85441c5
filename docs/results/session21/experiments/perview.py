"""Per-view train PSNR (masked, vs clean renders) of multiphase on a case; usage: perview.py ASSET SPEC [overrides-json]
SPEC: stdN | stdcKINDN"""
import sys, json, numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.metrics import psnr
asset, spec = sys.argv[1], sys.argv[2]
ov = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
if spec.startswith("stdc"):
    kind = spec[4:].rstrip("0123456789"); seed = int(spec[4 + len(kind):])
    tgt, msk, disp = bq._standard_corruption(case, seed=seed); tgt = bq._cast_views(tgt, kind)
else:
    tgt, msk, disp = bq._standard_corruption(case, seed=int(spec[3:]))
config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
out = case.renderer.render_numpy(case.train, res.textures)
clean = case.clean_train
def srgb(x): x = np.clip(x, 0, 1); return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
vals = []
for v in range(len(out)):
    m = clean[v, ..., 3] > 0.5
    e = np.mean((srgb(out[v, ..., :3])[m] - srgb(clean[v, ..., :3])[m]) ** 2)
    vals.append(-10 * np.log10(e))
ev = bq._metrics(case, res.textures)
print(spec, json.dumps(ov), "train", round(ev["train_psnr_masked"], 2), "views", " ".join(f"{x:.1f}" for x in vals))
if spec.startswith("stdc"):
    from warptex.failures import colour_shift
    for i, v in enumerate(range(1, len(tgt), 3)):
        k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
        _, m = colour_shift(np.ones((1, 1, 3), np.float32), k, np.random.default_rng([0, v, 5]))
        inv = np.linalg.inv(m)
        print("view", v, "inverse diag", np.diag(inv).round(3), "map diag", np.diag(res.colour_transforms[v][:, :3]).round(3),
              "max err", np.abs(res.colour_transforms[v][:, :3] - inv).max().round(3))
print("uncast maps max dev", [round(float(np.abs(res.colour_transforms[v] - np.eye(3, 4)).max()), 3) for v in range(len(tgt)) if v % 3 != 1])
import os
from skimage.io import imsave
tag = os.environ.get("TAG")
if tag:
    s8 = lambda x: (np.clip(srgb(x), 0, 1) * 255).astype(np.uint8)
    rows = [np.concatenate([s8(clean[v, ..., :3]), s8(tgt[v] if tgt is not None else clean[v, ..., :3]), s8(out[v, ..., :3]),
                            s8(np.abs(out[v, ..., :3] - clean[v, ..., :3]) * 4)], 0) for v in range(len(out))]
    imsave(f"/tmp/s21/pv_{tag}.png", np.concatenate(rows, 1))
