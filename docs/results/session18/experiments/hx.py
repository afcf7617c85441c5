"""Experiment driver: python hx.py ASSET METHOD 'overrides-json' CASE [CASE ...]
CASE: clean | box10 | paste50 | std | el4 | rigid4 | hue | exposure | mixed | stdmixed | light
Env CAP / WPOW read by the experimental estimator edits."""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate

asset, method, ov = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
asset = None if asset == "default" else asset
from dataclasses import replace
size = bq.QUALITY_SIZES[os.environ.get("SIZE", "quick")]
if os.environ.get("VIEWS"):
    size = replace(size, views=int(os.environ["VIEWS"]))
case = bq.quality_case(asset, size, "cpu")
tag = f"MMAX={os.environ.get('MMAX','-')} CAP={os.environ.get('CAP','-')}"
for spec in sys.argv[4:]:
    tgt = msk = disp = None
    if spec == "clean":
        pass
    elif spec.startswith("box") or spec.startswith("paste"):
        mode = "box" if spec.startswith("box") else "paste"
        f = int(spec[len(mode):]) / 100
        tgt = case.clean_train[..., :3].copy()
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    elif spec == "std":
        tgt, msk, disp = bq._standard_corruption(case)
    elif spec.startswith("std") and spec[3:].isdigit():
        tgt, msk, disp = bq._standard_corruption(case, seed=int(spec[3:]))
    elif spec.startswith("stdc"):
        kind, seed = spec[4:].rstrip("0123456789"), spec[4:][len(spec[4:].rstrip("0123456789")):]
        tgt, msk, disp = bq._standard_corruption(case, seed=int(seed or 0))
        tgt = bq._cast_views(tgt, kind)
    elif spec.startswith("el"):
        from warptex.corrupt import CorruptionConfig, corrupt_views
        c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                          CorruptionConfig(seed=0, amplitude_px=float(spec[2:]), amplitude_jitter=0.0, box_count_range=(0, 0)))
        tgt, msk, disp = c.corrupted, c.masks, c.displacements
    elif spec.startswith("rigid"):
        tgt, msk, disp = bq.rendered_shift(case, float(spec[5:]))
    elif spec in bq.CAST_KINDS:
        tgt = bq._cast_views(case.clean_train[..., :3], spec)
    elif spec == "light":
        from warptex.engine import Renderer
        from warptex.lights import LightRig
        other = LightRig(directions=np.array([[-0.6, 0.5, 0.6], [0.8, 0.3, -0.2]], np.float32),
                         colors=np.array([[1.2, 1.0, 0.8], [0.25, 0.3, 0.45]], np.float32),
                         ambient=np.array([0.12, 0.12, 0.14], np.float32))
        lit = Renderer(case.renderer.scene, shader="lambert", device="cpu", lights=other)
        tgt = lit.render_numpy(case.train, case.true_textures)[..., :3]
    else:
        raise SystemExit(f"unknown case {spec}")
    start = case.true_textures if os.environ.get("TRUE") else None
    t0 = time.time()
    row = bq.fit(case, method, tgt, msk, start=start, displacement=disp, tint=True, **ov)
    print(f"RES {os.path.basename(str(asset))} {spec} {method} {json.dumps(ov)} {tag} "
          f"train {row['train_psnr_masked']:.2f} held {row['heldout_psnr_masked']:.2f} ssim {row['train_ssim_masked']:.3f} tex {row.get('texture_psnr', float('nan')):.2f} "
          f"rec {row.get('grid_recovery', float('nan')):.2f} tint {row['tint']:.3f} {time.time()-t0:.0f}s", flush=True)
