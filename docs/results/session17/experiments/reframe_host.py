"""Host-side cost and results of fit_silhouettes at the paper size: coverage_of returns precomputed
silhouettes (no kernels). usage: PYTHONPATH=... python reframe_host.py OUT.npz (compare two versions' npz)."""
import sys, time, numpy as np
from warptex.cameras import fibonacci_cameras
from warptex.reframe import fit_silhouettes, boundary_reframing, centroid_shifts, _mismatch
V, R = 36, 1024
cams = fibonacci_cameras(np.zeros(3), 3.0, V, R, R)
yy, xx = np.mgrid[0:R, 0:R]
rng = np.random.default_rng(0)
cov = np.stack([((((yy - R / 2 - 5 * v) / (1 + 0.01 * v)) ** 2 + (xx - R / 2) ** 2) < (0.3 * R) ** 2) for v in range(V)]).astype(np.float32)
masks = np.stack([np.roll(np.roll(cov[v], v % 5, 1), v % 3, 0) for v in range(V)])
t0 = time.perf_counter(); out = fit_silhouettes(lambda c: cov, cams, masks); t = time.perf_counter() - t0
r = boundary_reframing(cams, cov, masks, 1.5)
np.savez(sys.argv[1], cx=out.cx, cy=out.cy, fx=out.fx, c2w=out.camera_to_world, s=r[0], z=r[1], ro=r[2],
         c=centroid_shifts(cov, masks), m=_mismatch(cov, masks))
print("fit_silhouettes host", round(t, 2), "s")
