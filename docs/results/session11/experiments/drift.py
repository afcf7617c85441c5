# Recovery of an elastic warp over the steps (callback), with / without the silhouette pre-fit (SIL=1).
import sys, os, numpy as np, warp as wp, importlib
wp.config.quiet = True
sys.path.insert(0, "/work/scratch/s11")
if os.environ.get("SIL"): import silpatch
if os.environ.get("FB"): import finepatch
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.reference.deformation import upsample_grid_dense
from warptex.config import preset
from warptex import optimize
import json
asset = None if sys.argv[1] == "default" else sys.argv[1]
px = float(sys.argv[2]); extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
case = quality_case(asset, QUALITY_SIZES[os.environ.get("SIZE", "quick")], "cpu")
c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
on = case.clean_train[..., 3] > 0.5
u = c.displacements[on]; rms = np.sqrt((u ** 2).sum(-1).mean())
V, H, W = on.shape
def cb(step, st):
    if step % 20 == 19:
        f = upsample_grid_dense(st["grids"].offsets_numpy(), H, W)
        import time; print(step, time.strftime("%T"), st["grids"].g, f"rec {1 - np.sqrt(((f[on] - u) ** 2).sum(-1).mean()) / rms:.3f}", flush=True)
cfg = preset("multiphase", maps=("base_color",), **extra)
r = optimize(case.renderer, case.train, c.corrupted, c.masks, cfg, textures=case.start_textures if not os.environ.get("TRUE") else case.true_textures, callback=cb)
print(_metrics(case, r.textures)["train_psnr_masked"])
