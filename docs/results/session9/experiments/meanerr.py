import sys, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, rendered_shift
from warptex.config import preset
from warptex.optimize import optimize
from warptex.reference.deformation import upsample_grid_dense
from dataclasses import replace
asset = None if sys.argv[1] == "default" else sys.argv[1]
px = float(sys.argv[2]); K = float(sys.argv[3])
case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
tgt, msk, disp = rendered_shift(case, px)
cfg = preset("multiphase", maps=("base_color",), grid_coarse_blur=K)
res = optimize(case.renderer, case.train, tgt, msk, cfg, textures=case.start_textures)
grids = res.grids
H, W = msk.shape[1:]
field = upsample_grid_dense(grids, H, W)
cov = case.clean_train[..., 3]
m = (field * cov[..., None]).sum((1, 2)) / cov.sum((1, 2))[:, None]
u = disp[:, 0, 0]
print("mean-shift error per view (px):", np.round(np.linalg.norm(m - u, axis=1), 3))
# second stage: cameras moved by the estimated mean, same targets, from the first texture
cams = replace(case.train, cx=case.train.cx + m[:, 0], cy=case.train.cy + m[:, 1])
from warptex.synthetic import evaluate
ev = evaluate(case, res.textures, with_flip=False)
print("stage1 train %.2f held %.2f" % (ev["train_psnr_masked"], ev["heldout_psnr_masked"]))
res2 = optimize(case.renderer, cams, tgt, msk, cfg, textures=res.textures)
ev2 = evaluate(case, res2.textures, with_flip=False)
print("stage2 (cameras recentred, from stage1 texture) train %.2f held %.2f" % (ev2["train_psnr_masked"], ev2["heldout_psnr_masked"]))
res3 = optimize(case.renderer, cams, tgt, msk, cfg, textures=case.start_textures)
ev3 = evaluate(case, res3.textures, with_flip=False)
print("stage3 (cameras recentred, from flat) train %.2f held %.2f" % (ev3["train_psnr_masked"], ev3["heldout_psnr_masked"]))
