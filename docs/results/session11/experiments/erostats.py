# Which benchmark cases get a shared matte erosion (old rule: median + MAD significance; new: + agreement)?
import sys, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, rendered_framing, rendered_shift, _standard_corruption
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.matte import outline_erosions, shared_erosion, MATTE_MIN_PX, MATTE_MAX_PX, MATTE_SIGNIFICANCE
from warptex.reframe import fit_silhouettes
def old_rule(e):
    m = np.median(e); se = 1.4826 * np.median(np.abs(e - m)) / np.sqrt(len(e))
    return m if MATTE_MIN_PX <= abs(m) <= MATTE_MAX_PX and abs(m) >= MATTE_SIGNIFICANCE * se else 0.0
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
    V, H, W = case.clean_train.shape[:3]
    cov = lambda c: case.renderer.uv_map(c).coverage.numpy().reshape(len(c), H, W)
    cases = {}
    for px in (2, 4, 8):
        c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
        cases[f"elastic{px}"] = c.masks
        cases[f"rigid{px}"] = rendered_shift(case, px)[1]
        cases[f"zoom{px}"] = rendered_framing(case, "zoom", px)[1]
        cases[f"roll{px}"] = rendered_framing(case, "roll", px)[1]
    cases["std"] = _standard_corruption(case)[1]
    from scipy.ndimage import binary_erosion, binary_dilation
    for n in (1, 2):
        cases[f"erode{n}"] = np.stack([binary_erosion(m > 0.5, iterations=n) for m in case.clean_train[..., 3]]).astype(np.float32)
        cases[f"dilate{n}"] = np.stack([binary_dilation(m > 0.5, iterations=n) for m in case.clean_train[..., 3]]).astype(np.float32)
    for k, m in cases.items():
        cams = fit_silhouettes(cov, case.train, m)
        e = outline_erosions(cov(cams), m)
        o, n = old_rule(e), shared_erosion(e)
        if o or n or k.startswith(("erode", "dilate")):
            print(asset and asset.split("/")[-1], k, "old", round(o, 3), "new", round(n, 3), np.round(e, 2).tolist(), flush=True)
