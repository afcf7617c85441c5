import os, sys, json, numpy as np
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from dataclasses import replace
asset = None if sys.argv[1] == "default" else sys.argv[1]
size = bq.QUALITY_SIZES["quick"]
if os.environ.get("TEX"): size = replace(size, texture=int(os.environ["TEX"]))
if os.environ.get("VIEWS"): size = replace(size, views=int(os.environ["VIEWS"]))
case = bq.quality_case(asset, size, "cpu")
tgt = case.clean_train[..., :3].copy(); boxm = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, "box", np.random.default_rng([0, v, 3]))
    boxm[v] = np.abs(tgt[v] - case.clean_train[v, ..., :3]).sum(-1) > 1e-6
m0 = case.masks if case.masks is not None else np.ones(tgt.shape[:3], np.float32)
WB = float(os.environ.get("WB", "0")); masks = (m0 * np.where(boxm, WB, 1.0)).astype(np.float32)
for method in sys.argv[2:]:
    row = bq.fit(case, method, tgt, masks, start=case.true_textures if os.environ.get("TRUE") else None)
    print("ORACLE WB", WB, "TRUE", os.environ.get("TRUE"), sys.argv[1], method, os.environ.get("VIEWS", "12"), f"train {row['train_psnr_masked']:.2f} held {row['heldout_psnr_masked']:.2f}", flush=True)
