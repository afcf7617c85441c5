"""Many quick-size multiphase fits in one process: train PSNR (masked) per (spec, overrides).
usage: multi.py ASSET OVERRIDES-JSON-LIST SPEC...   SPEC: stdN | stdcKINDN (as session 21's perview.py) | boxF | pasteF | elasticPX | zoomPX"""
import os, sys, json, time
import numpy as np
if os.environ.get("PRIOR_S0"):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import prior  # noqa: F401  (the experiment's refit)
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
asset, variants, specs = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3:]
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
for spec in specs:
    if spec.startswith("stdc"):
        kind = spec[4:].rstrip("0123456789"); seed = int(spec[4 + len(kind):])
        tgt, msk, _ = bq._standard_corruption(case, seed=seed); tgt = bq._cast_views(tgt, kind)
    elif spec.startswith("elastic"):  # the misalign suite's elastic rows: elasticPX
        from warptex.corrupt import CorruptionConfig, corrupt_views
        c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                          CorruptionConfig(seed=0, amplitude_px=int(spec[7:]), amplitude_jitter=0.0, box_count_range=(0, 0)))
        tgt, msk = c.corrupted, c.masks
    elif spec.startswith("zoom"):
        tgt, msk = bq.rendered_framing(case, "zoom", int(spec[4:]))[:2]
    elif spec.startswith(("box", "paste")):  # the hallucinate suite's targets: boxF / pasteF (percent)
        from warptex.failures import hallucinate
        mode = "box" if spec.startswith("box") else "paste"
        f = int(spec[len(mode):]) / 100
        tgt, msk = case.clean_train[..., :3].copy(), case.masks
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
    else:
        tgt, msk, _ = bq._standard_corruption(case, seed=int(spec[3:]))
    for ov in variants:
        t0 = time.time()
        config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
        res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
        ev = bq._metrics(case, res.textures)
        print(json.dumps({"asset": asset[-10:], "spec": spec, "ov": ov, "train": round(ev["train_psnr_masked"], 3),
                          "heldout": round(ev["heldout_psnr_masked"], 3), "s": round(time.time() - t0, 1)}), flush=True)
