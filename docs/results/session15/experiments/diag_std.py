"""Suzanne std corruption seed S: where the error sits. Writes a montage PNG."""
import os, sys, json, numpy as np
from PIL import Image
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
asset, seed = sys.argv[1], int(sys.argv[2]); ov = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
tgt, msk, disp = bq._standard_corruption(case, seed=seed)
cfg = preset(os.environ.get("METHOD", "multiphase"), maps=("base_color",), log_every=50, **{**case.corruption.get("overrides", {}), **ov})
res = optimize(case.renderer, case.train, tgt, msk, cfg, textures=case.start_textures)
print("metrics", {k: round(v, 3) for k, v in bq._metrics(case, res.textures).items() if isinstance(v, float)})
ren = case.renderer.render_numpy(case.train, res.textures)
rows = []
for v in range(len(tgt)):
    a = case.clean_train[v, ..., 3] > 0.5
    err = ren[v, ..., :3] - case.clean_train[v, ..., :3]
    e = (err**2).sum(-1)
    print(v, f"view mse {e[a].mean()/3:.2e}", "mean err", np.round(err[a].mean(0), 4), "top1% share", round(float(np.sort(e[a])[-max(1, a.sum()//100):].sum() / e[a].sum()), 2),
          "ct", np.round(np.diag(res.colour_transforms[v, :, :3]), 3) if res.colour_transforms is not None else None)
    srgb = lambda x: (np.clip(x, 0, 1) ** (1 / 2.2) * 255).astype(np.uint8)
    heat = np.clip(np.sqrt(e) * 10, 0, 1)
    rows.append(np.concatenate([srgb(tgt[v]), srgb(case.clean_train[v, ..., :3]), srgb(ren[v, ..., :3]), (np.stack([heat] * 3, -1) * 255).astype(np.uint8)], 1))
Image.fromarray(np.concatenate(rows[:6], 0)).save(f"std_{os.path.basename(asset)}_{seed}.png")
Image.fromarray(np.concatenate(rows[6:], 0)).save(f"std_{os.path.basename(asset)}_{seed}b.png")
if res.grids is not None: print("grid rms", float(np.sqrt((np.asarray(res.grids)**2).mean())))
