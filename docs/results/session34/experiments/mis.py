"""Multiphase on the misalignment suite's elastic and rigid 4 / 8 px cases (and the standard
corruption, draw 0) with OVERRIDES; train PSNR and the recovered share.
usage: OVERRIDES=JSON mis.py DEVICE SIZE ASSET"""
import json, os, sys, time
from warptex import bench_quality as bq
from warptex.corrupt import CorruptionConfig, corrupt_views

device, size, asset = sys.argv[1:4]
ov = json.loads(os.environ.get("OVERRIDES", "{}"))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
for kind in ("elastic", "rigid", "standard"):
    for px in ((4, 8) if kind != "standard" else (0,)):
        if kind == "elastic":
            c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                              CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
            tgt, msk, disp = c.corrupted, c.masks, c.displacements
        elif kind == "rigid":
            tgt, msk, disp = bq.rendered_shift(case, px)
        else:
            tgt, msk, disp = bq._standard_corruption(case, 0)
        t0 = time.time()
        row = bq.fit(case, "multiphase", tgt, msk, displacement=disp, label=f"{kind} {px}", **ov)
        print(json.dumps({"asset": asset[-12:], "size": size, "ov": ov, "case": f"{kind} {px}",
                          "train": round(row["train_psnr_masked"], 3), "recovered": round(row["grid_recovery"], 3) if row.get("grid_recovery") is not None else None,
                          "s": round(time.time() - t0, 1)}), flush=True)
