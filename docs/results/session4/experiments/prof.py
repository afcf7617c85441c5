import time, numpy as np
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.config import preset
from warptex.optimize import optimize
case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
for est in ("texel", "sampled"):
    for name in ("plain", "multiphase"):
        cfg = preset(name, maps=("base_color",), estimator=est, steps=100, log_every=50)
        t0 = time.perf_counter()
        r = optimize(case.renderer, case.train, case.targets, case.masks, cfg, textures=case.start_textures, profile=True)
        print(est, name, round(time.perf_counter() - t0, 2), {k: round(v, 2) for k, v in r.timings.items()}, flush=True)
