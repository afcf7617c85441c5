# Experiment: how much of an elastic warp do the silhouettes alone give (grids fitted on coverage vs mask)?
import sys, os, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.deformation import DeformationGrids
from warptex.reference.deformation import upsample_grid_dense
asset = None if sys.argv[1] == "default" else sys.argv[1]
px = float(sys.argv[2]); steps = int(sys.argv[3]) if len(sys.argv) > 3 else 40
blurk = float(os.environ.get("BK", "3")); smooth = float(os.environ.get("SM", "0.5")); levels = int(os.environ.get("LV", "4"))
minexp = float(os.environ.get("ME", "0.2"))
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
cov = case.clean_train[..., 3]
V, H, W = cov.shape
m = c.masks
tg = np.repeat(m[..., None], 3, -1).astype(np.float32)
grids = DeformationGrids(tg, m, 4, "cpu")
img = wp.array(np.repeat(cov[..., None], 4, -1).reshape(-1, 4).astype(np.float32), dtype=wp.vec4, device="cpu")
s = wp.zeros(V * H * W, dtype=float, device="cpu")
gfinal = int(min(64, max(4, round(max(H, W) / 16))))
on = cov > 0.5
u = c.displacements[on]; rms = np.sqrt((u ** 2).sum(-1).mean())
for step in range(steps):
    level = min(int(step / steps * levels), levels - 1)
    g = max(2, gfinal >> (levels - 1 - level))
    grids.resample(g)
    widen = 2.0 ** (levels - 1 - level)
    delta = min(0.5 * widen, max(0.5, 0.02 * max(H, W)))
    blur = max(blurk * delta, 1.0)
    grids.gauss_newton_step(img, s, wp.vec3(1, 1, 1), 0, 0, 1e-6, delta, smooth, 0.1, minexp, 1.0 * widen, 0.0, 1e-7, False, blur)
    if step % 10 == 9 or step == steps - 1:
        grids.resample(gfinal)
        f = upsample_grid_dense(grids.offsets_numpy(), H, W)
        grids.resample(g)
        print(step, g, f"recovery {1 - np.sqrt(((f[on] - u) ** 2).sum(-1).mean()) / rms:.3f}  rms {np.sqrt((f[on]**2).sum(-1).mean()):.2f} vs {rms:.2f}", flush=True)
