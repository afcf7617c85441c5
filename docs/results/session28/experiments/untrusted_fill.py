"""What filling the texels the uncertainty does not trust would give, after a multiphase run.

Per pixel, the trust u = min(1, 3 x view median sigma^2 / sigma_p^2) (the inlier weight without the
ceiling), at the last step; per texel, the footprint-weighted mean of the trust of the pixels that
sample it (bilinear taps of footprint_samples, as the back-projection); texels whose trust is
below tau are replaced by the pull-push fill of the texels at or above it (seams.fill_unseen),
and the train / held-out PSNR (masked) are reported. "oracle": trust 0 on the boxes' pixels.
usage: OVERRIDES_LIST='[{...}, ...]' CORRUPT=both|boxes untrusted_fill.py ASSET SEED"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.seams import bilinear_taps, fill_unseen, footprint_samples

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../session27/experiments"))
from halves import corrupted  # noqa: E402

asset, seed = sys.argv[1], int(sys.argv[2])
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
c = corrupted(case, seed, os.environ.get("CORRUPT", "both"))
obj = case.clean_train[..., 3] > 0.5
V, H, W = obj.shape
layout = case.start_textures.layouts["base_color"]
wt, ht = int(layout.widths[0]), int(layout.heights[0])
uvm = case.renderer.uv_map(case.train)
mat = uvm.material.numpy().reshape(V, -1)
uv, dx, dy = (a.numpy().reshape(V, -1, 2) for a in (uvm.uv, uvm.uv_dx, uvm.uv_dy))
taps = []  # per view: (pixel index, texel index, weight)
for v in range(V):
    sel = np.nonzero(mat[v] == 0)[0]
    pix, x, y, sw = footprint_samples(uv[v, sel], dx[v, sel], dy[v, sel], wt, ht)
    idx, tw = bilinear_taps(x, y, wt, ht)
    taps.append((np.broadcast_to(sel[pix], idx.shape).reshape(-1), idx.reshape(-1), (tw * sw[None]).reshape(-1)))


def trust_per_texel(u):
    num = np.zeros(wt * ht); den = np.zeros(wt * ht)
    for v, (p, t, w) in enumerate(taps):
        num += np.bincount(t, w * u[v].reshape(-1)[p], wt * ht)
        den += np.bincount(t, w, wt * ht)
    return (num / np.maximum(den, 1e-12)).reshape(ht, wt), (den > 0).reshape(ht, wt)


box_u = 1.0 - (c.box_masks & obj).astype(np.float64)
for ov in json.loads(os.environ["OVERRIDES_LIST"]):
    ov = dict(ov); method = ov.pop("preset", "multiphase")
    last = {}
    config = preset(method, maps=("base_color",), **ov)

    def cb(step, state):
        if step == config.steps - 1 and state["uncertainty"] is not None:
            last["s"] = state["uncertainty"].numpy().reshape(V, H, W).astype(np.float64)

    res = optimize(case.renderer, case.train, c.corrupted, c.masks, config, textures=case.start_textures, callback=cb)
    base = res.textures.image("base_color", 0).copy()
    row = {"corrupt": os.environ.get("CORRUPT", "both"), "preset": method, "ov": ov, "asset": asset[-12:], "draw": seed}
    ev = bq._metrics(case, res.textures)
    row["none"] = [round(ev["train_psnr_masked"], 2), round(ev["heldout_psnr_masked"], 2)]
    s = last.get("s")
    sources = {"oracle": box_u} if os.environ.get("ORACLE", "1") == "1" else {}
    if s is not None:
        u = np.zeros_like(s)
        for v in range(V):
            u[v] = np.minimum(1.0, 3.0 * np.exp(np.median(s[v][obj[v]]) - s[v]))
        sources["u"] = u
        # Guarded: a pixel whose sigma^2 is within g of zero (g / sigma^2 >= 1) is trusted
        # whatever its view's median (clean targets: nothing filled); "ug" g = 3e-3 (3 x the
        # inliers' ceiling), "ug1" 1e-3, "ug01" 1e-4.
        for tag, g in (("ug", 3e-3), ("ug1", 1e-3), ("ug01", 1e-4)):
            sources[tag] = np.maximum(u, np.minimum(1.0, g / np.exp(s)))
    for name, uu in sources.items():
        trust, seen = trust_per_texel(uu)
        for tau in (0.1, 0.25, 0.4):
            keep = ~seen | (trust >= tau)
            tex = res.textures.copy()
            tex.image("base_color", 0)[...] = fill_unseen(base, keep)
            ev = bq._metrics(case, tex)
            row[f"{name}@{tau}"] = [round(ev["train_psnr_masked"], 2), round(ev["heldout_psnr_masked"], 2),
                                    round(float((seen & ~keep).sum() / max(seen.sum(), 1)), 3)]
    print(json.dumps(row), flush=True)
