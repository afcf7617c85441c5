import sys, numpy as np, warp as wp; wp.config.quiet=True
from warptex.bench_quality import quality_case, QUALITY_SIZES, rendered_shift, rendered_framing
from warptex.corrupt import CorruptionConfig, corrupt_views
import warptex.reframe as R
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
V, H, W = case.clean_train.shape[:3]
cov = lambda c: case.renderer.uv_map(c).coverage.numpy().reshape(len(c), H, W)
def ratio(masks, label):
    cams = case.train; c = cov(cams); start = R._mismatch(c, masks); cur = cams
    for _ in range(3):
        s = R.centroid_shifts(c, masks)
        if not s.any(): break
        cur = cur.reframed(s); c = cov(cur)
    for blur in R.SILHOUETTE_BLURS:
        s, z, r = R.boundary_reframing(cur, c, masks, blur); cur = cur.reframed(s, z, r); c = cov(cur)
    print(label, np.round(np.sort(R._mismatch(c, masks) / np.maximum(start, 1e-9)), 2).tolist(), flush=True)
clean = case.clean_train[..., 3]
ratio(rendered_shift(case, 4)[1], "shift4")
for k in ("zoom", "roll"):
    for px in (2, 8):
        ratio(rendered_framing(case, k, px)[1], f"{k}{px}")
for px in (2, 4, 8):
    c = corrupt_views(case.clean_train[..., :3], clean, CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
    ratio(c.masks, f"elastic{px}")
