"""Half of each view hallucinated (opaque boxes or pasted texture; bench_quality.suite_hallucinate's
targets and seeds) at a benchmark size: plain and multiphase with the defaults, train / held-out
PSNR. One JSON line per fit. With env OVERRIDES (JSON) only multiphase runs, with them.
usage: [OVERRIDES=JSON] hal_size.py DEVICE SIZE FRACTION ASSET [MODE...]"""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate

device, size, f, asset = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
modes = sys.argv[5:] or ("box", "paste")
ov = json.loads(os.environ.get("OVERRIDES", "{}"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
for mode in modes:
    tgt = case.clean_train[..., :3].copy()
    for v in range(len(tgt)):
        tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    for method in ("multiphase",) if ov else ("plain", "multiphase"):
        t0 = time.time()
        row = bq.fit(case, method, tgt, **ov)
        print(json.dumps({"asset": asset[-12:], "size": size, "views": len(tgt), "mode": mode, "fraction": f,
                          "method": method, "ov": ov, "train": round(row["train_psnr_masked"], 3),
                          "heldout": round(row["heldout_psnr_masked"], 3), "s": round(time.time() - t0, 1)}), flush=True)
