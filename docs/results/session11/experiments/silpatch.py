# Monkeypatch: fit the grids on the silhouettes alone (coverage vs target mask) before the first step.
import os, numpy as np, warp as wp
import importlib; O = importlib.import_module("warptex.optimize")
from warptex.deformation import DeformationGrids
_init = O._ViewBatch.__init__
STEPS = int(os.environ.get("SIL_STEPS", "80")); SM = float(os.environ.get("SIL_SM", "0.2"))
BK = float(os.environ.get("SIL_BK", "3")); ME = float(os.environ.get("SIL_ME", "0.2"))
def sil_fit(cov, mask, gfinal, levels=4, device="cpu"):
    V, H, W = cov.shape
    tg = np.repeat(mask[..., None], 3, -1).astype(np.float32)
    grids = DeformationGrids(tg, mask, 2, device)
    img = wp.array(np.repeat(cov[..., None], 4, -1).reshape(-1, 4).astype(np.float32), dtype=wp.vec4, device=device)
    s = wp.zeros(V * H * W, dtype=float, device=device)
    for step in range(STEPS):
        level = min(int(step / STEPS * levels), levels - 1)
        g = max(2, gfinal >> (levels - 1 - level))
        grids.resample(g)
        widen = 2.0 ** (levels - 1 - level)
        delta = min(0.5 * widen, max(0.5, 0.02 * max(H, W)))
        blur = max(BK * delta, 1.0)
        grids.gauss_newton_step(img, s, wp.vec3(1, 1, 1), 0, 0, 1e-6, delta, SM, 0.1, ME, 1.0 * widen, 0.0, 1e-7, False, blur)
    grids.resample(gfinal)
    return grids.offsets_numpy()
def __init__(self, engine, cameras, index, target_images, target_masks, mask_name, config, layouts, device):
    _init(self, engine, cameras, index, target_images, target_masks, mask_name, config, layouts, device)
    if not (config.use_deformation and self.grids.has_silhouette):
        return
    V, H, W = len(self.cameras), self.cameras.height, self.cameras.width
    cov = self.coverage.numpy().reshape(V, H, W)
    mask = self.grids.mask.numpy().reshape(V, H, W)
    off = sil_fit(cov, mask, self.grids.g, config.grid_levels, device)
    self.grids.assign_offsets(off)
    _, weight = self.grids.warp(self.coverage)
O._ViewBatch.__init__ = __init__
