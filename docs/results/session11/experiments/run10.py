import sys, json, time, numpy as np, importlib
import os
sys.path.insert(0, "/work/scratch/s10")
if os.environ.get("HIST"): import hist
if os.environ.get("DBG"): import dbg
if os.environ.get("CLEAR"): import clear
if os.environ.get("ORACLE"): import oracle
if os.environ.get("BLUR_K"): import blurgn
if os.environ.get("SIL"): import silpatch
if os.environ.get("FB"): import finepatch
if os.environ.get("MATTE"): import mattepatch
import warp as wp
wp.config.quiet = True
from warptex.bench_quality import quality_case, QUALITY_SIZES, fit, texture_tint, _metrics
from warptex.failures import colour_shift, shift_views
from warptex.config import preset
opt = importlib.import_module("warptex.optimize")
asset = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] != "default" else None
which = sys.argv[2]
extra = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
if os.environ.get("RC") is not None: extra["recentre_cameras"] = tuple(float(x) for x in os.environ["RC"].split(",") if x)
START = sys.argv[4] if len(sys.argv) > 4 else "flat"
METHOD = sys.argv[5] if len(sys.argv) > 5 else "multiphase"
from dataclasses import replace as _rp
case = quality_case(asset, _rp(QUALITY_SIZES[os.environ.get("SIZE", "quick")], views=int(os.environ.get("NV", "0")) or QUALITY_SIZES[os.environ.get("SIZE", "quick")].views), "cpu")
import functools
if START == "true": fit = functools.partial(fit, start=case.true_textures)
V = len(case.train)
def cast(kind):
    tgt = case.clean_train[..., :3].copy()
    for i, v in enumerate(np.arange(V)[np.arange(V) % 3 == 1]):
        k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
        tgt[v], _ = colour_shift(tgt[v], k, np.random.default_rng([0, int(v), 5]))
    return tgt
for item in which.split(","):
    t0 = time.time()
    if item.startswith("erode") or item.startswith("dilate"):
        from scipy.ndimage import binary_erosion, binary_dilation
        op = binary_erosion if item.startswith("erode") else binary_dilation
        n = int(item.lstrip("erodilat"))
        msk = np.stack([op(m > 0.5, iterations=n) for m in case.clean_train[..., 3]]).astype(np.float32)
        row = fit(case, METHOD, case.clean_train[..., :3].copy(), msk, **extra)
    elif item.startswith("zoom") or item.startswith("roll"):
        from warptex.bench_quality import rendered_framing
        tgt, msk, disp = rendered_framing(case, item[:4], float(item[4:]))
        row = fit(case, METHOD, tgt, msk, displacement=disp, **extra)
    elif item.startswith("crigid"):
        from warptex.failures import shift_cameras
        cams, disp = shift_cameras(case.train, float(item[6:]))
        r = case.renderer.render_numpy(cams, case.true_textures)
        row = fit(case, METHOD, r[..., :3].copy(), r[..., 3].copy(), displacement=disp, **extra)
    elif item.startswith("rigid"):
        px = float(item[5:])
        tgt, msk, disp = shift_views(case.clean_train[..., :3], case.clean_train[..., 3], px)
        row = fit(case, METHOD, tgt, msk, displacement=disp, **extra)
    elif item.startswith("elastic"):
        from warptex.corrupt import CorruptionConfig, corrupt_views
        c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=int(item[7:]), amplitude_jitter=0.0, box_count_range=(0, 0)))
        row = fit(case, METHOD, c.corrupted, c.masks, displacement=c.displacements, **extra)
    elif item.startswith("box") or item.startswith("paste"):
        from warptex.failures import hallucinate
        mode = "box" if item.startswith("box") else "paste"
        f = int(item[len(mode):]) / 100
        tgt = case.clean_train[..., :3].copy()
        for v in range(len(tgt)):
            tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
        row = fit(case, METHOD, tgt, **extra)
    elif item.startswith("std") and item != "std":
        from warptex.bench_quality import _standard_corruption
        tgt, msk, disp = _standard_corruption(case)
        kind = item[3:]
        for i, v in enumerate(np.arange(V)[np.arange(V) % 3 == 1]):
            k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
            tgt[v], _ = colour_shift(tgt[v], k, np.random.default_rng([0, int(v), 5]))
        row = fit(case, METHOD, tgt, msk, displacement=disp, **extra)
    elif item == "std":
        from warptex.bench_quality import _standard_corruption
        tgt, msk, disp = _standard_corruption(case)
        row = fit(case, METHOD, tgt, msk, displacement=disp, **extra)
    elif item == "clean":
        row = fit(case, METHOD, **extra)
    else:
        row = fit(case, METHOD, cast(item), **extra)
    print(START, METHOD, item, extra, {k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items() if k in ("train_psnr_masked", "heldout_psnr_masked", "texture_psnr", "grid_recovery", "colour_map_deviation", "train_ssim_masked", "grid_rms_px")}, f"{time.time()-t0:.0f}s", flush=True)
