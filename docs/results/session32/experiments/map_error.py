"""Where the map's own error lies after a fit from the true texture (quick size, standard
corruption, draw 0): each texel of the 256^2 base colour binned by how many training pixels
sample it at level 0 (nearest texel of the pixel's uv; the sampler's lod says whether that pixel
sees the map at full resolution), with the bin's share of the map's squared error inside the UV
islands. Env OVERRIDES (JSON list of override sets, default '[{}]').
usage: map_error.py ASSET   ("default" = the bundled asset)"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.seams import island_mask

asset = sys.argv[1]
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
targets, masks, _ = bq._standard_corruption(case, seed=0)
true = case.true_textures.image("base_color", 0)
Ht, Wt = true.shape[:2]
island = island_mask(case.renderer.scene, 0, Ht, Wt, margin=0.0)
uvm = case.renderer.uv_map(case.train)
uv, mat, cov = uvm.uv.numpy(), uvm.material.numpy(), uvm.coverage.numpy()
lod = uvm.lod["base_color"].numpy()
seen = (mat >= 0) & (cov > 0)
best = None
for flip in (False, True):  # the uv convention: the one whose texels fall inside the islands
    v = 1.0 - uv[:, 1] if flip else uv[:, 1]
    row = np.clip((v * Ht).astype(int), 0, Ht - 1)
    col = np.clip((uv[:, 0] % 1.0 * Wt).astype(int), 0, Wt - 1)
    inside = island[row[seen], col[seen]].mean()
    if best is None or inside > best[0]:
        best = (inside, row, col)
_, row, col = best
sharp = seen & (lod < 1.0)
hits = np.zeros((Ht, Wt), int); np.add.at(hits, (row[sharp], col[sharp]), 1)
touched = np.zeros((Ht, Wt), bool); touched[row[seen], col[seen]] = True
bins = [("no level-0 pixel, seen minified", island & touched & (hits == 0)), ("1 pixel", island & (hits == 1)),
        ("2-3", island & (hits >= 2) & (hits <= 3)), ("4+", island & (hits >= 4)),
        ("no pixel near it", island & ~touched & (hits == 0))]
print(json.dumps({"asset": asset[-12:], "uv_inside_islands": round(float(best[0]), 3),
                  "bins": {k: int(m.sum()) for k, m in bins}}), flush=True)
for ov in json.loads(os.environ.get("OVERRIDES", "[{}]")):
    res = optimize(case.renderer, case.train, targets, masks, preset("multiphase", maps=("base_color",), **ov),
                   textures=case.true_textures)
    out = res.textures.image("base_color", 0)
    err = ((out - true) ** 2).mean(-1)
    total = err[island].sum()
    ev = bq._metrics(case, res.textures)
    print(json.dumps({"ov": ov, "train": round(ev["train_psnr_masked"], 2), "texture": round(ev["texture_psnr"], 2),
                      "share_of_error": {k: round(float(err[m].sum() / total), 3) for k, m in bins},
                      "rms_in_bin": {k: round(float(np.sqrt(err[m].mean())) if m.any() else 0.0, 4) for k, m in bins}}),
          flush=True)
