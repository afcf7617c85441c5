"""The case of hal_oracle.py, hal_separation.py and hal_refit.py: session 28's `cases.py hal`
quick-size case (half of each view's object in opaque boxes, the same seeds)."""
from dataclasses import replace

import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate


def half_boxed(asset: str, views: int = 12):
    """(case, targets [V,H,W,3], boxed [V,H,W] bool, object [V,H,W] bool)."""
    size = replace(bq.QUALITY_SIZES["quick"], views=views)
    case = bq.quality_case(None if asset == "default" else asset, size, "cpu")
    tgt = case.clean_train[..., :3].copy()
    boxed = np.zeros(tgt.shape[:3], bool)
    for v in range(len(tgt)):
        tgt[v], boxed[v] = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, "box", np.random.default_rng([0, v, 3]))
    return case, tgt, boxed, case.clean_train[..., 3] > 0.5
