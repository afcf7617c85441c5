"""Experiment (not in the library): the overlap start as full 3 x 3 maps instead of diagonal gains,
so that a hue cast's cross terms are held from the first step too. Each view's diagonal start
(colour_overlap.overlap_gains) is refined by IRLS (Cauchy weights on the cells' residual norms,
scale 1.4826 x their median, a light ridge toward the diagonal) of consensus ~ A own over the
view's shared cells. Imported, it replaces warptex.optimize.overlap_maps.
Run: FULL3=1 python full3.py ASSET OVERRIDES-JSON-LIST SPEC...  (session 22's multi.py arguments)"""
import importlib, os, runpy, sys
import numpy as np
from warptex import colour_overlap as co
from warptex.colour import _IDENTITY, median_gauge

RIDGE = float(os.environ.get("FULL3_RIDGE", "1e-3"))


def overlap_matrices(colours, min_views=3, min_cells=8, floor=1e-4, iterations=6):
    V = colours.shape[0]
    gains = co.overlap_gains(colours, min_views, min_cells, floor)
    A = np.repeat(np.eye(3)[None], V, 0) * gains[:, None, :]  # diag(gains)
    seen = np.isfinite(colours).all(-1)
    shared = seen.sum(0) >= min_views
    if not shared.any():
        return A
    consensus = co.nanmedian(np.where(seen[..., None], colours, np.nan)[:, shared], 0)
    for v in range(V):
        ok = seen[v, shared] & (colours[v, shared] > floor).all(-1) & (consensus > floor).all(-1)
        if ok.sum() < max(min_cells, 12):
            continue
        X, Y = colours[v, shared][ok], consensus[ok]
        A0 = A[v].copy()
        Av = A0.copy()
        for _ in range(iterations):
            r = np.linalg.norm(Y - X @ Av.T, axis=1)
            scale = 1.4826 * np.median(r) + 1e-12
            w = 1.0 / (1.0 + (r / (2.385 * scale)) ** 2)
            XtX = (X * w[:, None]).T @ X
            lam = RIDGE * np.trace(XtX) / 3
            Av = np.linalg.solve(XtX + lam * np.eye(3), (X * w[:, None]).T @ Y + lam * A0.T).T
        A[v] = Av
    return A


def overlap_maps(uv, material, valid, target, materials, cells):
    A = overlap_matrices(co.cell_colours(uv, material, valid, target, cells, materials))
    maps = np.repeat(_IDENTITY[None], len(A), 0)
    maps[:, :, :3] = A
    return median_gauge(maps)


if os.environ.get("FULL3") == "1":
    importlib.import_module("warptex.optimize").overlap_maps = overlap_maps

if __name__ == "__main__":
    sys.argv[0] = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "session22", "experiments", "multi.py")
    runpy.run_path(sys.argv[0], run_name="__main__")
