"""The colour maps started from the targets' own colour statistics (per view and channel, the
median of the object's pixels over the median of those across views: diagonal gains), then the
default refits. usage: statinit.py ASSET SPEC (as perview.py)"""
import os, sys, json, numpy as np
import warptex.colour as C
from warptex import bench_quality as bq
asset, spec = sys.argv[1], sys.argv[2]
_case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
if spec.startswith("stdc"):
    kind = spec[4:].rstrip("0123456789"); seed = int(spec[4 + len(kind):])
    tgt, msk, _ = bq._standard_corruption(_case, seed=seed); tgt = bq._cast_views(tgt, kind)
else:
    tgt, msk, _ = bq._standard_corruption(_case, seed=int(spec[3:]))
med = np.stack([np.median(tgt[v][msk[v] > 0.5], 0) for v in range(len(tgt))])  # [V,3]
ref = np.median(med, 0)
gains = ref / np.maximum(med, 1e-6)
init_maps = np.repeat(C._IDENTITY[None], len(tgt), 0)
for v in range(len(tgt)):
    init_maps[v, :, :3] = np.diag(gains[v])
init_maps = C.median_gauge(init_maps)
print("init gains", np.round(gains, 3).tolist())
orig_init = C.ViewColourTransforms.__init__
def init(self, views, *a, **k):
    orig_init(self, views, *a, **k)
    self.current = init_maps[:views].copy()
    self.transforms.assign(self.current.reshape(-1).astype(np.float32))
C.ViewColourTransforms.__init__ = init
sys.argv = [sys.argv[0], asset, spec]
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "perview.py")).read())
