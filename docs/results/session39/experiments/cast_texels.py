"""Session 39: where a hue cast's cost sits in the texture. The cast case of session 33's
cast_oracle.py (views 1, 4, 7, ... cast, on the standard corruption, multiphase with the
defaults) at env SIZE (default quick; or TEXTURE,VIEWS,RESOLUTION,HELDOUT) on env DEVICE (default cpu), in one of three modes:
  clipped    the benchmark's casts (bench_quality.colour_shift: clipped at 0)
  unclipped  the same matrices, the negative channels kept (session 38's cast_noclip.py)
  unshifted  no cast
Each texel of the base colour is classed by the views that see it (a training pixel, unboxed,
whose uv falls in it, nearest texel): by an uncast view, by cast views only, or by none. One
JSON line per draw: train PSNR, and per class the texel count, the mean squared error of the
texture against the true one (linear RGB), and the training pixels (object coverage, boxed or
not) whose texel is of that class: their count, their mean squared error of the final render
against the clean view (sRGB, as the PSNR) and their share of the whole squared error, so that
the cost of a cast can be read per class against the unshifted run; then the same pixels in bins
of the uncast views' share of their texel's unboxed pixels (`by_uncast_share`: [low, high,
pixels, mean squared error]).
env MAPS=held: the maps start at the casts' exact inverses and are held there (cast_oracle.py's
held mode; meaningless with mode unshifted).
usage: [MAPS=held] [OVERRIDES=JSON] cast_texels.py ASSET KIND MODE [DRAWS [FIRST]]  (OVERRIDES: OptimizeConfig fields)"""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.failures import colour_shift
from warptex.metrics import linear_to_srgb
from warptex.optimize import optimize

asset, kind, mode = sys.argv[1:4]
draws = int(sys.argv[4]) if len(sys.argv) > 4 else 3
size = os.environ.get("SIZE", "quick")
if "," in size:  # TEXTURE,VIEWS,RESOLUTION,HELDOUT: a size between the named ones
    bq.QUALITY_SIZES[size] = bq.QualitySize(*map(int, size.split(",")))
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], os.environ.get("DEVICE", "cpu"))
V = len(case.clean_train)
cast = np.zeros(V, bool); cast[1::3] = True
if mode == "unclipped":
    _shift = colour_shift

    def unclipped(image, k, rng):
        _, m = _shift(np.zeros((1, 1, 3), np.float32), k, rng)
        return np.einsum("rc,hwc->hwr", m.astype(np.float64), image).astype(np.float32), m

    bq.colour_shift = unclipped

extra = json.loads(os.environ.get("OVERRIDES", "{}"))
if os.environ.get("MAPS") == "held":  # cast_oracle.py's held mode: the maps at the casts' exact inverses all run
    import importlib
    exact_maps = np.repeat(np.eye(3, 4)[None], V, 0)
    kinds = ("hue", "exposure", "white_balance")
    for v in range(1, V, 3):
        k = kinds[(v // 3) % 3] if kind == "mixed" else kind
        _, m = colour_shift(np.zeros((1, 1, 3), np.float32), k, np.random.default_rng([0, v, 5]))
        exact_maps[v, :, :3] = np.linalg.inv(m.astype(np.float64))
    opt_module = importlib.import_module("warptex.optimize")
    opt_module.overlap_maps = lambda *a, **k: exact_maps.copy()
    extra = {"colour_prior": 1e6, "colour_prior_end": 1.0, **extra}
uvm = case.renderer.uv_map(case.train)
H, W = uvm.height, uvm.width
uv = uvm.uv.numpy().reshape(V, H, W, 2)
mat = uvm.material.numpy().reshape(V, H, W)
truth = case.true_textures.image("base_color", 0)
TH, TW = truth.shape[:2]
tx = np.clip(np.floor(np.mod(uv[..., 0], 1.0) * TW).astype(int), 0, TW - 1)
ty = np.clip(np.floor(np.mod(uv[..., 1], 1.0) * TH).astype(int), 0, TH - 1)
texel = ty * TW + tx

first = int(sys.argv[5]) if len(sys.argv) > 5 else 0
for seed in range(first, first + draws):
    t0 = time.time()
    std, msk, _ = bq._standard_corruption(case, seed)
    tgt = std if mode == "unshifted" else bq._cast_views(std, kind)
    seen = (mat >= 0) & (np.asarray(msk).reshape(V, H, W) > 0)
    by_uncast = np.zeros(TH * TW, bool); by_cast = np.zeros(TH * TW, bool); clipped_px = np.zeros(TH * TW, bool)
    n_uncast = np.zeros(TH * TW); n_cast = np.zeros(TH * TW)  # unboxed training pixels on each texel
    for v in range(V):
        sel = texel[v][seen[v]]
        (by_cast if cast[v] else by_uncast)[sel] = True
        np.add.at(n_cast if cast[v] else n_uncast, sel, 1.0)
        if cast[v]:
            low = (np.asarray(tgt[v])[seen[v]] <= 1e-4).any(-1)
            clipped_px[sel[low]] = True
    classes = {"uncast": by_uncast, "cast_only": by_cast & ~by_uncast, "cast_only_clipped": by_cast & ~by_uncast & clipped_px,
               "none": ~(by_cast | by_uncast)}
    res = optimize(case.renderer, case.train, tgt, msk, preset("multiphase", maps=("base_color",), **extra), textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    err = ((res.textures.image("base_color", 0) - truth) ** 2).mean(-1).reshape(-1)
    render = np.asarray(case.renderer.render_numpy(case.train, res.textures))[..., :3]
    pix = ((linear_to_srgb(render) - linear_to_srgb(np.asarray(case.clean_train)[..., :3])) ** 2).mean(-1)
    obj = mat >= 0
    row = {"asset": asset[-12:], "size": size, "kind": kind, "mode": mode, "ov": os.environ.get("OVERRIDES", ""), "maps": os.environ.get("MAPS", "default"), "draw": seed, "train": round(ev["train_psnr_masked"], 3),
           "object_px": int(obj.sum()), "srgb_mse_all": float(pix[obj].mean())}
    for name, sel in classes.items():
        px = obj & sel[texel]  # the training pixels whose texel is of this class
        row[name] = {"texels": int(sel.sum()), "texel_mse": float(err[sel].mean()) if sel.any() else None,
                     "pixels": int(px.sum()), "pixel_sse_share": float(pix[px].sum() / pix[obj].sum()) if px.any() else 0.0,
                     "pixel_mse": float(pix[px].mean()) if px.any() else None}
    # The uncast views' share of each texel's pixels, in bins: where the cast views hold most of
    # a texel's evidence, a channel they clip leaves it weakly constrained.
    share = n_uncast / np.maximum(n_uncast + n_cast, 1.0)
    edges = (0.0, 1e-9, 0.25, 0.5, 0.75, 1.0 - 1e-9, 1.0 + 1e-9)
    row["by_uncast_share"] = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (n_uncast + n_cast > 0) & (share >= lo) & (share < hi)
        px = obj & sel[texel]
        row["by_uncast_share"].append([lo, hi, int(px.sum()), float(pix[px].mean()) if px.any() else None])
    row["s"] = round(time.time() - t0, 1)
    print(json.dumps(row), flush=True)
