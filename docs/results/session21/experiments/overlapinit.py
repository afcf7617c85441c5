"""The colour maps started from the views' overlap (a target-only estimate, before any texture):
each view's target colours averaged per texture cell (uv map, CELLS^2 cells), the cells two or
more views see compared with their median across views, and per view a least-squares map of its
colours onto that consensus (diagonal gains, or the full 3x3 with FULL=1), Cauchy-reweighted;
then the median gauge and the default refits. usage: overlapinit.py ASSET SPEC (as perview.py)"""
import os, sys, json, numpy as np
import warptex.colour as C
from warptex import bench_quality as bq
asset, spec = sys.argv[1], sys.argv[2]
cells = int(os.environ.get("CELLS", "32"))
_case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
if spec.startswith("stdc"):
    kind = spec[4:].rstrip("0123456789"); seed = int(spec[4 + len(kind):])
    tgt, msk, _ = bq._standard_corruption(_case, seed=seed); tgt = bq._cast_views(tgt, kind)
elif spec.startswith("std"):
    tgt, msk, _ = bq._standard_corruption(_case, seed=int(spec[3:]))
else:  # a cast kind on clean targets
    tgt, msk = bq._cast_views(_case.clean_train[..., :3], spec), _case.masks
uvm = _case.renderer.uv_map(_case.train)
V, H, W = uvm.views, uvm.height, uvm.width
uv = uvm.uv.numpy().reshape(V, H * W, 2); cov = uvm.coverage.numpy().reshape(V, H * W)
cell = np.clip((uv[..., 1] % 1 * cells).astype(int), 0, cells - 1) * cells + np.clip((uv[..., 0] % 1 * cells).astype(int), 0, cells - 1)
col = np.full((V, cells * cells, 3), np.nan)
for v in range(V):
    ok = (cov[v] > 0.5) & (np.asarray(msk[v]).reshape(-1) > 0.5)
    t = tgt[v].reshape(-1, 3)[ok]
    c = cell[v][ok]
    n = np.bincount(c, minlength=cells * cells)
    for k in range(3):
        s = np.bincount(c, t[:, k], minlength=cells * cells)
        col[v, :, k] = np.where(n >= 4, s / np.maximum(n, 1), np.nan)
seen = np.isfinite(col[..., 0])
shared = seen.sum(0) >= 3
consensus = np.nanmedian(col[:, shared], 0)  # [S,3]
maps = np.repeat(C._IDENTITY[None], V, 0)
full = os.environ.get("FULL") == "1"
for v in range(V):
    m = seen[v, shared]
    x, y = col[v, shared][m], consensus[m]
    if len(x) < 8:
        continue
    w = np.ones(len(x))
    if not full:  # per channel the median log ratio: a box's bright cells have no leverage
        ok = (x > 1e-4).all(1) & (y > 1e-4).all(1)
        maps[v, :, :3] = np.diag(np.exp(np.median(np.log(y[ok]) - np.log(x[ok]), 0)))
        continue
    for it in range(10):
        if full:
            a = np.linalg.lstsq(x * np.sqrt(w)[:, None], y * np.sqrt(w)[:, None], rcond=None)[0].T
        else:
            a = np.diag((w[:, None] * x * y).sum(0) / np.maximum((w[:, None] * x * x).sum(0), 1e-12))
        r2 = ((x @ a.T - y) ** 2).sum(1)
        w = 1.0 / (1.0 + r2 / (9.0 * np.median(r2) + 1e-12))
    maps[v, :, :3] = a
maps = C.median_gauge(maps)
print("init maps diag", np.round([np.diag(maps[v, :, :3]) for v in range(V)], 3).tolist(), "shared cells", int(shared.sum()))
orig_init = C.ViewColourTransforms.__init__
def init(self, views, *a, **k):
    orig_init(self, views, *a, **k)
    self.current = maps[:views].copy()
    self.transforms.assign(self.current.reshape(-1).astype(np.float32))
C.ViewColourTransforms.__init__ = init
if os.environ.get("INIT_ONLY"):
    sys.exit()
sys.argv = [sys.argv[0], asset, spec if spec.startswith("std") else "std0"] if False else [sys.argv[0], asset, spec]
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "perview.py")).read())
