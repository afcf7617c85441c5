import sys, numpy as np, warp as wp; wp.config.quiet=True
from scipy.ndimage import binary_erosion, binary_dilation
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.failures import frame_cameras, shift_cameras
import warptex.reframe as R
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
V, H, W = case.clean_train.shape[:3]
cov = lambda c: case.renderer.uv_map(c).coverage.numpy().reshape(len(c), H, W)
clean = case.clean_train[..., 3]
for label in ("zoom4", "roll4", "crigid4", "erode1", "dilate1"):
    if label.startswith("crigid"):
        truth, _ = shift_cameras(case.train, 4.0)
        masks = cov(truth)
    elif label in ("erode1", "dilate1"):
        op = binary_erosion if label == "erode1" else binary_dilation
        masks = np.stack([op(m > 0.5) for m in clean]).astype(np.float32); truth = case.train
    else:
        truth, _ = frame_cameras(case.train, clean, label[:4], 4.0); masks = cov(truth)
    found = R.fit_silhouettes(cov, case.train, masks, similarity=True)
    ts, tz, tr = R.reframing_of(case.train, truth); fs, fz, fr = R.reframing_of(case.train, found)
    print(label, "zoom err", np.round(fz - tz, 4).tolist(), "roll err", np.round(fr - tr, 4).tolist(), "shift err", np.round(np.abs(fs - ts).max(), 2), flush=True)
