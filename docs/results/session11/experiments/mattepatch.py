# Monkeypatch: the over-black outline comparison uses the target mask with its edge moved back by the
# view's fitted erosion (shift + erosion on the blurred outlines), so an eroded matte is not read as a warp.
import os, numpy as np, warp as wp, importlib
from scipy.ndimage import gaussian_filter, distance_transform_edt
O = importlib.import_module("warptex.optimize")
from warptex.deformation import DeformationGrids
_init = O._ViewBatch.__init__
def erosions(cov, masks, blurs=(1.5, 1.0)):
    V = cov.shape[0]; e = np.zeros(V)
    for v in range(V):
        a = gaussian_filter(cov[v].astype(np.float64), blurs[-1]); b = gaussian_filter(masks[v].astype(np.float64), blurs[-1])
        gy, gx = np.gradient(a); band = np.hypot(gx, gy) > 1e-4
        if band.sum() < 16: continue
        D = np.stack([-gx[band], -gy[band], np.hypot(gx, gy)[band]], 1)
        p = np.linalg.lstsq(D, (b - a)[band], rcond=None)[0]
        e[v] = p[2]
    return e
def grow(mask, g):
    inside = mask > 0.5
    din = distance_transform_edt(inside); dout = distance_transform_edt(~inside)
    sd = np.where(inside, -(din - 0.5), dout - 0.5)
    return np.clip(0.5 + g - sd, 0, 1).astype(np.float32)
def __init__(self, engine, cameras, index, target_images, target_masks, mask_name, config, layouts, device):
    _init(self, engine, cameras, index, target_images, target_masks, mask_name, config, layouts, device)
    V, H, W = len(self.cameras), self.cameras.height, self.cameras.width
    cov = self.coverage.numpy().reshape(V, H, W); m = self.grids.mask.numpy().reshape(V, H, W)
    e = erosions(cov, m)
    if os.environ.get("MDBG"): print("erosion", np.round(e, 2))
    if os.environ.get("MMED"): e = np.full(V, np.median(e))
    om = np.stack([grow(m[v], -e[v]) if abs(e[v]) > 0.05 else m[v] for v in range(V)])
    self.grids.outline_mask = wp.array(om.reshape(-1), dtype=float, device=device)
O._ViewBatch.__init__ = __init__
_ci = DeformationGrids.coarse_images
def coarse_images(self, image, sigma):
    om = getattr(self, "outline_mask", None)
    if om is None: return _ci(self, image, sigma)
    m = self.mask; self.mask = om
    try: return _ci(self, image, sigma)
    finally: self.mask = m
DeformationGrids.coarse_images = coarse_images
