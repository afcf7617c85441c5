import sys, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.config import preset
from warptex.optimize import optimize
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.reference.deformation import upsample_grid_dense
from warptex.metrics import psnr
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
clean = case.clean_train
c = corrupt_views(clean[..., :3], clean[..., 3], CorruptionConfig(seed=0, amplitude_px=4, amplitude_jitter=0.0, box_count_range=(0, 0)))
cov = clean[..., 3]
um = (c.displacements * cov[..., None]).sum((1, 2)) / cov.sum((1, 2))[:, None]
for rc in ((0.4, 0.7), ()):
    res = optimize(case.renderer, case.train, c.corrupted, c.masks, preset("multiphase", maps=("base_color",), recentre_cameras=rc), textures=case.start_textures)
    f = upsample_grid_dense(res.grids, 128, 128)
    img = case.renderer.render_numpy(case.train, res.textures)
    pv = [psnr(img[v, ..., :3], clean[v, ..., :3], cov[v]) for v in range(12)]
    rec = [1 - np.sqrt((((f[v] - c.displacements[v]) ** 2).sum(-1) * cov[v]).sum() / cov[v].sum()) / np.sqrt(((c.displacements[v] ** 2).sum(-1) * cov[v]).sum() / cov[v].sum()) for v in range(12)]
    print(rc, "total %.2f" % psnr(img[..., :3], clean[..., :3], cov))
    print("  mean u  ", np.round(um, 2).tolist())
    print("  camshift", np.round(res.camera_shifts, 2).tolist())
    print("  psnr/view", np.round(pv, 1).tolist())
    print("  recovery ", np.round(rec, 2).tolist())
