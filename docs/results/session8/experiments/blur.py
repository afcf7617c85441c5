import numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.corrupt import CorruptionConfig, corrupt_views, apply_displacement
from warptex.metrics import psnr
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
    clean = case.clean_train
    c = corrupt_views(clean[..., :3], clean[..., 3], CorruptionConfig(seed=0, amplitude_px=1, amplitude_jitter=0.0, box_count_range=(0, 0)))
    back = np.stack([apply_displacement(c.corrupted[v], -c.displacements[v]) for v in range(len(clean))])
    half = np.stack([apply_displacement(apply_displacement(clean[v, ..., :3], np.full(clean.shape[1:3] + (2,), 0.5, np.float32)), np.full(clean.shape[1:3] + (2,), -0.5, np.float32)) for v in range(len(clean))])
    m = clean[..., 3] > 0.999
    print(asset or "default", "corrupted vs clean %.2f" % psnr(c.corrupted, clean[..., :3], m.astype(np.float32)),
          "unwarped by the true field %.2f" % psnr(back, clean[..., :3], m.astype(np.float32)),
          "half-pixel there and back %.2f" % psnr(half, clean[..., :3], m.astype(np.float32)))
