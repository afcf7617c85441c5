"""Which of the texels the untrusted fill picks were worth filling, against their Adam pull
(adam.Adam.pull) at the end of the run: per candidate texel (seen, trust < untrusted_fill) the
error against the true map before and after the fill, binned by the pull, and the train PSNR
the fill would give with each pull bound (the fill re-run offline from the same run's state).
usage: [QSIZE=medium] pull_probe.py quick SEED ASSET   (multiphase defaults, the standard corruption, quick size)
       [RATES=paper SIZE=texture=1024,views=12,resolution=256] pull_probe.py speed   (the stand-in)"""
import json, os, sys
from dataclasses import replace
import numpy as np
import importlib
wo = importlib.import_module("warptex.optimize")
from warptex import untrusted

captured = {}
real_fill = wo.fill_untrusted


def spy(batches, params, layouts, names, config, H, W, render_batch, rgb_weights, pulls=None):
    captured["before"] = {n: params[n].numpy().copy() for n in names}
    captured["pulls"] = pulls
    captured["layouts"] = layouts
    fields = untrusted.pixel_fields(batches, render_batch, rgb_weights, config, H, W)
    captured["trust"] = {n: untrusted.texel_trust(batches, fields, n) for n in names}
    return real_fill(batches, params, layouts, names, config, H, W, render_batch, rgb_weights, pulls)


wo.fill_untrusted = spy
mode = sys.argv[1]
if mode == "quick":
    from warptex import bench_quality as bq
    from warptex.config import preset
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../session27/experiments"))
    from halves import corrupted
    seed, asset = int(sys.argv[2]), sys.argv[3]
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[os.environ.get("QSIZE", "quick")], "cpu")
    c = corrupted(case, seed, "both")
    config = preset("multiphase", maps=("base_color",), untrusted_fill=0.25, untrusted_at=1.0, untrusted_pull=np.inf)
    res = wo.optimize(case.renderer, case.train, c.corrupted, c.masks, config, textures=case.start_textures)
    evaluate = lambda tex: bq._metrics(case, tex)["train_psnr_masked"]
    truth = case.true_textures
else:
    from warptex import bench
    size = bench.SIZES["quick"]
    if os.environ.get("SIZE"):
        size = replace(size, **{k: int(v) for k, v in (kv.split("=") for kv in os.environ["SIZE"].split(","))})
    if os.environ.get("RATES") == "paper":
        p = bench.SIZES["paper"]
        size = replace(size, texture_lr=p.texture_lr, grid_lr=p.grid_lr, uncertainty_lr=p.uncertainty_lr,
                       lr_decay=p.lr_decay, steps=p.steps)
    renderer, case = bench.make(size, "cpu")
    config = replace(bench._speed_config(size), untrusted_fill=0.25, untrusted_at=1.0, untrusted_pull=np.inf)
    res = wo.optimize(renderer, case.train, case.targets, case.masks, config, textures=case.start_textures)
    evaluate = lambda tex: bench.evaluate(case, tex, with_flip=False)["train_psnr_masked"]
    truth = case.true_textures

name = "base_color"
layout = captured["layouts"][name]
C = layout.channels
before = captured["before"][name].reshape(-1, C)
trust, sampled = captured["trust"][name]
pull = captured["pulls"][name].reshape(-1, C).max(1)
# the true map in MapLayout order: material by material
true_flat = np.zeros_like(before)
for m in range(len(layout.offsets)):
    if not layout.has(m):
        continue
    o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
    img = truth.image(name, m)
    true_flat[o // C: o // C + w * h] = np.asarray(img, np.float32)[..., :C].reshape(-1, C)
after = res.textures  # the fill with no pull bound
after_flat = np.concatenate([np.asarray(after.image(name, m), np.float32)[..., :C].reshape(-1, C)
                             for m in range(len(layout.offsets)) if layout.has(m)])
cand = sampled & (trust < 0.25)
seen = sampled
err_b = np.abs(before - true_flat).mean(1)
err_a = np.abs(after_flat - true_flat).mean(1)
out = {"mode": mode, "argv": sys.argv[1:], "candidates": int(cand.sum()), "seen": int(seen.sum()),
       "psnr_fill_all": round(evaluate(after), 3)}
bins = [0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 10]
rows = []
for lo, hi in zip(bins[:-1], bins[1:]):
    sel = cand & (pull >= lo) & (pull < hi)
    rows.append({"pull": f"[{lo},{hi})", "n": int(sel.sum()),
                 "err_before": round(float(err_b[sel].mean()), 4) if sel.any() else None,
                 "err_after": round(float(err_a[sel].mean()), 4) if sel.any() else None,
                 "helped": int((err_a[sel] < err_b[sel]).sum())})
    srows = seen & ~cand & (pull >= lo) & (pull < hi)
    rows[-1]["seen_not_candidates"] = int(srows.sum())
out["bins"] = rows
sq_b, sq_a = ((before - true_flat) ** 2).mean(1), ((after_flat - true_flat) ** 2).mean(1)
out["candidates_sq_err"] = [round(float(sq_b[cand].sum()), 3), round(float(sq_a[cand].sum()), 3)]
out["seen_texture_psnr"] = [round(float(-10 * np.log10(sq.mean())), 3) for sq in (sq_b[seen], sq_a[seen])]
# the PSNR each pull bound would give: refill offline from `before` with the bound
for bound in (0.1, 0.2, 0.3, 0.5, 0.7):
    data = before.copy()
    t = np.where(pull < bound, trust, 1.0)
    for m in range(len(layout.offsets)):
        if not layout.has(m):
            continue
        o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
        region = slice(o // C, o // C + w * h)
        s_, t_ = seen[region].reshape(h, w), t[region].reshape(h, w)
        img, done = untrusted.fill_from_sources(data[region].reshape(h, w, C), s_ & (t_ >= 0.25), s_ & (t_ < 0.25))
        data[region] = img.reshape(-1, C)
    tex = after.copy()
    for m in range(len(layout.offsets)):
        if layout.has(m):
            o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
            tex.data[name][o: o + w * h * C] = data[o // C: o // C + w * h].reshape(-1)
    out[f"psnr_pull_{bound}"] = round(evaluate(tex), 3)
    out[f"filled_pull_{bound}"] = int(((pull < bound) & cand).sum())
# the candidates opened (eroded, then dilated back, by OPEN texels): thin lines of untrusted
# texels (edges the residual misalignment keeps in dispute) dropped, compact patches kept
from scipy import ndimage
pull_bound = float(os.environ.get("PULL", "0.3"))
for radius in (1, 2, 3):
    data = before.copy()
    t = np.where(pull < pull_bound, trust, 1.0)
    n_filled = 0
    for m in range(len(layout.offsets)):
        if not layout.has(m):
            continue
        o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
        region = slice(o // C, o // C + w * h)
        s_, t_ = seen[region].reshape(h, w), t[region].reshape(h, w)
        want = ndimage.binary_opening(s_ & (t_ < 0.25), structure=np.ones((3, 3), bool), iterations=radius) & s_
        img, done = untrusted.fill_from_sources(data[region].reshape(h, w, C), s_ & ~want, want)
        n_filled += int(done.sum())
        data[region] = img.reshape(-1, C)
    tex = after.copy()
    for m in range(len(layout.offsets)):
        if layout.has(m):
            o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
            tex.data[name][o: o + w * h * C] = data[o // C: o // C + w * h].reshape(-1)
    out[f"psnr_open_{radius}"] = round(evaluate(tex), 3)
    out[f"filled_open_{radius}"] = n_filled
# and no fill at all
tex = after.copy()
tex.data[name][:] = before.reshape(-1)
out["psnr_no_fill"] = round(evaluate(tex), 3)
print(json.dumps(out), flush=True)
