import sys, numpy as np, importlib
import warp as wp; wp.config.quiet=True
from scipy.ndimage import binary_erosion, binary_dilation
from warptex.bench_quality import quality_case, QUALITY_SIZES, rendered_shift, rendered_framing
from warptex.corrupt import CorruptionConfig, corrupt_views
R = importlib.import_module("warptex.reframe")
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
V, H, W = case.clean_train.shape[:3]
cov = lambda c: np.asarray(case.renderer.uv_map(c).coverage.numpy() if hasattr(case.renderer.uv_map(c).coverage, "numpy") else case.renderer.uv_map(c).coverage).reshape(V, H, W)
def ratio(masks, label):
    cams = case.train
    before = cov(cams); start = R._mismatch(before, masks)
    cur, c = cams, before
    for _ in range(3):
        s, z, r = R.moment_reframing(cur, c, masks)
        cur = cur.reframed(s, z, r); c = cov(cur)
    end = R._mismatch(c, masks)
    per = (np.abs(np.diff(before, axis=1)).sum((1, 2)) + np.abs(np.diff(before, axis=2)).sum((1, 2)))
    print(label, "ratio", np.round(end / np.maximum(start, 1e-9), 2).tolist(), "after px", np.round(end / per, 3).tolist(), flush=True)
clean = case.clean_train[..., 3]
ratio(rendered_shift(case, 4)[1], "crigid4")
ratio(rendered_framing(case, "zoom", 4)[1], "zoom4")
ratio(rendered_framing(case, "roll", 4)[1], "roll4")
for px in (2, 4, 8):
    c = corrupt_views(case.clean_train[..., :3], clean, CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
    ratio(c.masks, f"elastic{px}")
ratio(np.stack([binary_erosion(m > 0.5) for m in clean]).astype(np.float32), "erode1")
ratio(np.stack([binary_dilation(m > 0.5) for m in clean]).astype(np.float32), "dilate1")
