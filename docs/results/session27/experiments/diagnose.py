"""Where does the fast default rate lose on the quick size's torus? Multiphase on the standard
corruption with the defaults and with other rates: texture error of the base colour by how many
views see each texel, and the training renders' error inside the boxes and outside them.
usage: OVERRIDES_LIST='[{}, {"texture_lr": 0.005, "lr_decay": 0.05}]' CORRUPT=both|warp|boxes|none diagnose.py ASSET SEED
(an entry's "preset" key picks the preset, default multiphase)"""
import json, os, sys, time
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

from halves import corrupted

asset, seed = sys.argv[1], int(sys.argv[2])
size = bq.QUALITY_SIZES[os.environ.get("SIZE", "quick")]
case = bq.quality_case(None if asset == "default" else asset, size, "cpu")
kind = os.environ.get("CORRUPT", "both")
c = corrupted(case, seed, kind)
tgt, msk, boxes = c.corrupted, c.masks, c.box_masks
uvm = case.renderer.uv_map(case.train)
mat, uv = uvm.material.numpy(), uvm.uv.numpy()
lay = case.true_textures.layouts["base_color"]
V = len(tgt)
P = mat.size // V
views_of = np.zeros(lay.size // 3, np.int32)
for v in range(V):
    sl = slice(v * P, (v + 1) * P)
    m, u = mat[sl], uv[sl]
    ok = m >= 0
    idx = []
    for mm in np.unique(m[ok]):
        if lay.offsets[mm] < 0:
            continue
        w, h = lay.widths[mm], lay.heights[mm]
        sel = ok & (m == mm)
        uu = u[sel] - np.floor(u[sel])
        x = np.clip((uu[:, 0] * w).astype(int), 0, w - 1)
        y = np.clip((uu[:, 1] * h).astype(int), 0, h - 1)
        idx.append(lay.offsets[mm] // 3 + y * w + x)
    idx = np.concatenate(idx) if idx else np.zeros(0, int)
    views_of[np.unique(idx)] += 1
seen = views_of > 0
true = case.true_textures.data["base_color"].reshape(-1, 3)
box = boxes & (case.clean_train[..., 3] > 0.5)  # the corruption's boxes on the object
obj = case.clean_train[..., 3] > 0.5
print(json.dumps({"asset": asset, "texels_seen": int(seen.sum()),
                  "share_by_views": {k: round(float(((views_of == k) if k < 4 else (views_of >= 4)).sum() / seen.sum()), 3) for k in (1, 2, 3, 4)},
                  "box_share_of_object": round(float(box.sum() / obj.sum()), 3)}), flush=True)
for ov in json.loads(os.environ.get("OVERRIDES_LIST", '[{}, {"texture_lr": 0.005, "lr_decay": 0.05}]')):
    t0 = time.time()
    ov = dict(ov); method = ov.pop("preset", "multiphase")
    config = preset(method, maps=("base_color",), **ov)
    res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
    ev = bq._metrics(case, res.textures)
    err = np.abs(res.textures.data["base_color"].reshape(-1, 3) - true).mean(1)
    by = {k: round(float(err[(views_of == k) if k < 4 else (views_of >= 4)].mean()), 4) for k in (1, 2, 3, 4)}
    img = case.renderer.render_numpy(case.train, res.textures)[..., :3]
    e2 = ((img - case.clean_train[..., :3]) ** 2).mean(-1)
    inside = float(e2[box].mean()) if box.any() else 0.0
    outside = float(e2[obj & ~box].mean())
    print(json.dumps({"corrupt": kind, "preset": method, "ov": ov, "train": round(ev["train_psnr_masked"], 2), "heldout": round(ev["heldout_psnr_masked"], 2),
                      "tex_err_by_views": by, "train_mse_in_boxes": round(inside, 6), "train_mse_outside": round(outside, 6),
                      "share_of_error_in_boxes": round(inside * box.sum() / (inside * box.sum() + outside * (obj & ~box).sum()), 3),
                      "s": round(time.time() - t0, 1)}), flush=True)
