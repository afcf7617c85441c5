import numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.failures import shift_views
from warptex.corrupt import apply_displacement
from warptex.metrics import psnr
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
    clean = case.clean_train
    m = (clean[..., 3] > 0.999).astype(np.float32)
    out = []
    for px in (2, 4):
        tgt, msk, disp = shift_views(clean[..., :3], clean[..., 3], px)
        back = np.stack([apply_displacement(tgt[v], -disp[v]) for v in range(len(clean))])
        out.append("rigid %d px moved back %.2f" % (px, psnr(back, clean[..., :3], m)))
    print(asset or "default", "; ".join(out), flush=True)
