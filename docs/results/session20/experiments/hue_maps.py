"""Issue 10, Suzanne's hue casts on the standard corruption: does each cast view's colour map undo
its cast? usage: python hue_maps.py ASSET KIND|none [SEED] [overrides-json]; prints, per view, the
fitted map's largest distance from the cast's inverse (cast views) or from the identity (the
others), and the fit's train / held-out PSNR and tint."""
import json, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.failures import colour_shift
from warptex.optimize import optimize

asset = None if sys.argv[1] == "default" else sys.argv[1]
kind, seed = sys.argv[2], int(sys.argv[3]) if len(sys.argv) > 3 else 0
ov = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
import os
if os.environ.get("CLEAN"):  # CLEAN=1: the clean renders, cast (the colour suite's clean rows)
    tgt, msk = case.clean_train[..., :3].copy(), case.masks
else:
    tgt, msk, disp = bq._standard_corruption(case, seed=seed)
casts = {}
for i, v in enumerate(range(1, len(tgt), 3) if kind != "none" else []):  # none: the unshifted run
    k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
    tgt[v], casts[v] = colour_shift(tgt[v], k, np.random.default_rng([0, v, 5]))
config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
result = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
m = bq._metrics(case, result.textures)
print(f"{'clean ' if os.environ.get('CLEAN') else ''}{kind} seed {seed} {ov}: train {m['train_psnr_masked']:.2f} held {m['heldout_psnr_masked']:.2f} "
      f"tint {bq.texture_tint(case, result.textures):.4f}")
for v, a in enumerate(result.colour_transforms):
    want = np.linalg.inv(casts[v]) if v in casts else np.eye(3)
    err = np.abs(a[:, :3] - want).max()
    diag = np.abs(a[:, :3] - np.diag(np.diag(a[:, :3]))).max()
    print(f"  view {v:2d} {'cast' if v in casts else '    '} |A - want| {err:.4f}  off-diagonal {diag:.4f}")
