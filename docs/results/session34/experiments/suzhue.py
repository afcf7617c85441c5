import numpy as np
from warptex import bench_quality as bq
from warptex.failures import colour_shift
case = bq.quality_case("/work/main/.assets/suzanne/Suzanne.gltf", bq.QUALITY_SIZES["quick"], "cpu")
V = len(case.clean_train)
for v in range(1, V, 3):
    t = case.clean_train[v, ..., :3].reshape(-1, 3).astype(np.float64)
    m = case.clean_train[v, ..., 3].reshape(-1) > 0.5
    cast, M = colour_shift(case.clean_train[v, ..., :3], "hue", np.random.default_rng([0, v, 5]))
    c = cast.reshape(-1, 3).astype(np.float64)[m]; t = t[m]
    g = (c * t).sum(0) / (c * c).sum(0)  # best diagonal map cast -> clean
    res = t - c * g
    full, *_ = np.linalg.lstsq(c, t, rcond=None)
    print(v, "clean rms %.4f" % np.sqrt((t ** 2).mean()), "diag residual rms %.5f" % np.sqrt((res ** 2).mean()),
          "full residual %.6f" % np.sqrt(((t - c @ full) ** 2).mean()), "gains", np.round(g, 3), "clip frac %.3f" % (c <= 1e-4).any(1).mean())
