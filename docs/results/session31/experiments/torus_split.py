"""Where the torus's point-1 gap lies at the quick size: the defaults against 5e-3 constant (the
sweep's best there), the standard corruption's draw 0, the train views' squared error against the
clean renders split by the pixel's texel (nearest, level 0): seen by one view or by more, and
under a box in some view (any view's box pixel samples it) or not. Prints each class's share of
the pixels and of each run's total squared error.
usage: python3 torus_split.py ASSET|default [SEED]"""
import sys

import numpy as np

from warptex import bench_quality as bq
from warptex.config import preset
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.optimize import optimize

asset = sys.argv[1]
seed = int(sys.argv[2]) if len(sys.argv) > 2 else 0
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                  CorruptionConfig(seed=seed, amplitude_px=0.008 * case.train.width, box_count_range=(2, 2)))
uvm = case.renderer.uv_map(case.train)
V, H, W = uvm.views, uvm.height, uvm.width
mat = uvm.material.numpy().reshape(V, H * W)
uv = uvm.uv.numpy().reshape(V, H * W, 2)
T = case.true_textures.layouts["base_color"].widths[0]
key = np.full((V, H * W), -1, np.int64)
on = mat >= 0
u = np.clip((uv[..., 0] % 1.0) * T, 0, T - 1).astype(np.int64)
v = np.clip((uv[..., 1] % 1.0) * T, 0, T - 1).astype(np.int64)
key[on] = (mat[on] * T * T + v[on] * T + u[on])
views = {}
boxed = set(np.unique(key[c.box_masks.reshape(V, -1) & on]).tolist())
for i in range(V):
    for k in np.unique(key[i][on[i]]):
        views[k] = views.get(k, 0) + 1
count = np.zeros_like(key)
count[on] = [views[k] for k in key[on]]
under = np.zeros_like(on)
under[on] = [k in boxed for k in key[on]]
classes = {"1 view, boxed": (count == 1) & under, "1 view, clean": (count == 1) & ~under & on,
           "2+ views, boxed": (count >= 2) & under, "2+ views, clean": (count >= 2) & ~under & on}
clean = case.clean_train[..., :3].reshape(V, H * W, 3)
print(f"{asset} seed {seed}: pixel share " + ", ".join(f"{n} {m.sum() / on.sum():.2f}" for n, m in classes.items()))
for label, rates in (("defaults", {}), ("5e-3 constant", {"texture_lr": 5e-3, "lr_decay": 1.0})):
    cfg = preset("multiphase", maps=("base_color",), log_every=400, **rates)
    res = optimize(case.renderer, case.train, c.corrupted, c.masks, cfg, textures=case.start_textures)
    img = case.renderer.render_numpy(case.train, res.textures)[..., :3].reshape(V, H * W, 3)
    se = ((img - clean) ** 2).sum(-1)
    total = se[on].sum()
    print(f"  {label:14s} train MSE {se[on].mean():.3e}; error share " +
          ", ".join(f"{n} {se[m].sum() / total:.2f} (MSE {se[m].mean():.2e})" for n, m in classes.items()), flush=True)
