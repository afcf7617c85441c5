import sys, numpy as np, warp as wp
wp.config.quiet = True
from dataclasses import replace
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.config import preset
from warptex.optimize import optimize
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.metrics import psnr
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
clean = case.clean_train; cov = clean[..., 3]
c = corrupt_views(clean[..., :3], clean[..., 3], CorruptionConfig(seed=0, amplitude_px=4, amplitude_jitter=0.0, box_count_range=(0, 0)))
um = (c.displacements * cov[..., None]).sum((1, 2)) / cov.sum((1, 2))[:, None]
for name, cams in (("oracle -mean", replace(case.train, cx=case.train.cx - um[:, 0], cy=case.train.cy - um[:, 1])), ("half", replace(case.train, cx=case.train.cx + 0.5 * um[:, 0], cy=case.train.cy + 0.5 * um[:, 1])), ("oracle mean", replace(case.train, cx=case.train.cx + um[:, 0], cy=case.train.cy + um[:, 1]))):
    res = optimize(case.renderer, cams, c.corrupted, c.masks, preset("multiphase", maps=("base_color",), recentre_cameras=()), textures=case.start_textures)
    img = case.renderer.render_numpy(case.train, res.textures)
    print(name, "train %.2f" % psnr(img[..., :3], clean[..., :3], cov), flush=True)
