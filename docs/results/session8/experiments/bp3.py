import sys, json, numpy as np, warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics
from warptex.initialization import initial_textures, BackprojectConfig
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy()
tgt[0] = [0.9, 0.1, 0.1]; tgt[1] = [0.1, 0.9, 0.1]
for bpc in ({}, {"consensus_scale": 0.15}, {"consensus_scale": 0.1}):
    st = initial_textures(case.renderer, case.train, tgt, case.masks, "backproject", case.start_textures, BackprojectConfig(**bpc))
    r = _metrics(case, st); print(bpc, "train %.2f" % r["train_psnr_masked"])
