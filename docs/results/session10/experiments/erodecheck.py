import sys, numpy as np, warp as wp; wp.config.quiet=True
from scipy.ndimage import binary_erosion, binary_dilation
from warptex.bench_quality import quality_case, QUALITY_SIZES
import warptex.reframe as R
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
    V, H, W = case.clean_train.shape[:3]
    cov = lambda c: case.renderer.uv_map(c).coverage.numpy().reshape(len(c), H, W)
    clean = case.clean_train[..., 3]
    for op in (binary_erosion, binary_dilation):
        for n in (1, 2):
            m = np.stack([op(x > 0.5, iterations=n) for x in clean]).astype(np.float32)
            f = R.fit_silhouettes(cov, case.train, m)
            print(asset, op.__name__, n, "unmoved" if f is case.train else [np.round(x, 3).tolist() for x in R.reframing_of(case.train, f)], flush=True)
