"""Per view: share of its object pixels whose texel (256^2 map, 4x4-texel cells) no other view sees."""
import sys, numpy as np
from warptex import bench_quality as bq
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
uvm = case.renderer.uv_map(case.train)
V, H, W = uvm.views, uvm.height, uvm.width
uv = uvm.uv.numpy().reshape(V, H * W, 2); cov = uvm.coverage.numpy().reshape(V, H * W)
cell = int(sys.argv[2]) if len(sys.argv) > 2 else 8
n = 256 // cell
ids = np.clip((uv[..., 1] * n).astype(int), 0, n - 1) * n + np.clip((uv[..., 0] * n).astype(int), 0, n - 1)
seen = np.zeros((V, n * n), bool)
for v in range(V):
    seen[v, ids[v][cov[v] > 0.5]] = True
count = seen.sum(0)
for v in range(V):
    m = cov[v] > 0.5
    print(f"view {v:2d} pixels {m.sum():6d} solo {np.mean(count[ids[v][m]] == 1):.3f} <=2 {np.mean(count[ids[v][m]] <= 2):.3f}")
