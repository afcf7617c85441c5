"""Session 40: the hallucinate suite's pasted-texture case (bench_quality.suite_hallucinate, the
views' own patches pasted elsewhere, partly from off the object: black pixels inside the mask)
with multiphase's defaults, the colour fits' clipped-share gate on (the default, 0.01) and off
(None, session 38's fit). One JSON line per fit with the number of views the gate left out.
usage: [SIZE=quick] [DEVICE=cpu] [FRACTIONS=0.5] paste_gate.py ASSET [ASSET ...]"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate

for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[os.environ.get("SIZE", "quick")],
                           os.environ.get("DEVICE", "cpu"))
    for f in (float(x) for x in os.environ.get("FRACTIONS", "0.5").split(",")):
        tgt = case.clean_train[..., :3].copy()
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, "paste", np.random.default_rng([0, v, 3]))
        share = [float(((tgt[v] <= 1e-4).any(-1) & (case.masks[v] > 0.5)).mean() / max((case.masks[v] > 0.5).mean(), 1e-9))
                 for v in range(len(tgt))]
        for gate in ("default", None):
            extra = {} if gate == "default" else {"colour_clipped_share": None}
            row = bq.fit(case, "multiphase", tgt, label=f"multiphase, paste {int(f * 100)}%, gate {gate}", **extra)
            print(json.dumps({"asset": asset[-14:], "fraction": f, "gate": gate, "train": round(row["train_psnr_masked"], 3),
                              "heldout": round(row["heldout_psnr_masked"], 3), "clipped_views": row.get("colour_clipped_views"),
                              "max_black_share": round(max(share), 4), "s": round(row["wall_s"], 1)}), flush=True)
