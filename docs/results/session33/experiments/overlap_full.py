"""Session 33 diagnostic: could the overlap start give full 3 x 3 maps for hue casts? Captures the
overlap start's inputs from a 1-step run (capture mode), then fits each view's cell colours onto the
cells' median by IRLS (Cauchy weights) and prints the entries' error against the casts' exact inverses.
usage: overlap_full.py capture ASSET KIND SEED OUT.npz | overlap_full.py fit OUT.npz KIND"""
import importlib, sys
import numpy as np

if sys.argv[1] == "capture":
    from warptex import bench_quality as bq
    from warptex.config import preset
    from warptex.optimize import optimize
    om = importlib.import_module("warptex.optimize")
    asset, kind, seed, out = sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
    original = om.overlap_maps

    def capture(uv, material, valid, target, materials, cells):
        np.savez(out, uv=uv, material=material, valid=valid, target=target, materials=materials, cells=cells)
        return original(uv, material, valid, target, materials, cells)

    om.overlap_maps = capture
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
    std, msk, _ = bq._standard_corruption(case, seed)
    tgt = std if kind == "none" else bq._cast_views(std, kind)
    optimize(case.renderer, case.train, tgt, msk, preset("multiphase", maps=("base_color",), steps=1),
             textures=case.start_textures)
    sys.exit()

from warptex.colour_overlap import cell_colours, nanmedian, overlap_gains
from warptex.failures import colour_shift
d = np.load(sys.argv[2]); cast = sys.argv[3]
col = cell_colours(d["uv"], d["material"], d["valid"], d["target"], int(d["cells"]), int(d["materials"]))
V = col.shape[0]
truth = np.repeat(np.eye(3)[None], V, 0)
if cast != "none":
    for v in range(1, V, 3):
        _, m = colour_shift(np.zeros((1, 1, 3), np.float32), cast, np.random.default_rng([0, v, 5]))
        truth[v] = np.linalg.inv(m)
seen = np.isfinite(col).all(-1); shared = seen.sum(0) >= 3
cons = nanmedian(np.where(seen[..., None], col, np.nan)[:, shared], 0)
own = col[:, shared]
gains = overlap_gains(col)
for v in range(V):
    ok = seen[shared][v] if False else seen[:, shared][v] & (own[v] > 1e-4).all(-1) & (cons > 1e-4).all(-1)
    x, y = own[v][ok], cons[ok]  # y ~ A x
    w = np.ones(len(x))
    A = np.diag(gains[v])
    for it in range(20):  # IRLS, Cauchy weights on the relative residual
        r = np.linalg.norm(y - x @ A.T, axis=1) / np.maximum(np.linalg.norm(y, axis=1), 1e-6)
        c = 2.0 * np.median(r) + 1e-9
        w = 1.0 / (1.0 + (r / c) ** 2)
        xw = x * w[:, None]
        A = np.linalg.solve(xw.T @ x, xw.T @ y).T
    ed = (w * np.sum((y - x * gains[v]) ** 2, 1)).sum(); ef = (w * np.sum((y - x @ A.T) ** 2, 1)).sum()
    print(v, "n", ok.sum(), "diag err %.3f full err %.3f" % (np.abs(np.diag(gains[v]) - truth[v]).max(), np.abs(A - truth[v]).max()),
          "energy full/diag %.3f" % (ef / ed))
