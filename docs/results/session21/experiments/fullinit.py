"""The overlap start with full 3x3 maps: from the diagonal median-ratio start, Cauchy-reweighted
least squares of each view's cell colours onto the consensus (cells_for cells). usage: fullinit.py ASSET SPEC"""
import os, sys, json, numpy as np
import warptex.colour as C
import warptex.colour_overlap as O
orig = O.overlap_maps
def full_maps(uv, material, valid, target, materials, cells):
    colours = O.cell_colours(uv, material, valid, target, cells, materials)
    g = O.overlap_gains(colours)
    seen = np.isfinite(colours).all(-1); shared = seen.sum(0) >= 3
    consensus = np.nanmedian(np.where(seen[..., None], colours, np.nan)[:, shared], 0)
    maps = np.repeat(C._IDENTITY[None], len(g), 0)
    for v in range(len(g)):
        a = np.diag(g[v])
        ok = seen[v, shared]
        x, y = colours[v, shared][ok], consensus[ok]
        if len(x) >= 32:
            for _ in range(10):
                r2 = ((x @ a.T - y) ** 2).sum(1)
                w = 1.0 / (1.0 + r2 / (9.0 * np.median(r2) + 1e-12))
                sw = np.sqrt(w)[:, None]
                a = np.linalg.lstsq(x * sw, y * sw, rcond=None)[0].T
        maps[v, :, :3] = a
    print("FULLMAPS", np.round(np.abs(maps[:, :, :3] - np.eye(3)).max((1, 2)), 3).tolist(), flush=True)
    return C.median_gauge(maps)
O.overlap_maps = full_maps
import importlib; OPT = importlib.import_module("warptex.optimize")
OPT.overlap_maps = full_maps
sys.argv = [sys.argv[0], sys.argv[1], sys.argv[2], json.dumps({"colour_init": "overlap"})]
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "perview.py")).read())
