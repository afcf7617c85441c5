# experiment: low-pass (normalized Gaussian) render and target at the coarse grid levels
import os, numpy as np, warp as wp
from scipy import ndimage
import warptex.deformation as dm
K = float(os.environ.get("BLUR_K", "1"))
orig = dm.DeformationGrids.gauss_newton_step
def nblur(rgb, m, sigma):  # rgb [V,H,W,3], m [V,H,W]
    f = lambda a: ndimage.gaussian_filter(a, (0, sigma, sigma) + ((0,) if a.ndim == 4 else ()), mode="constant")
    num = f(rgb * m[..., None]); den = f(m)
    return num / np.maximum(den, 1e-6)[..., None]
def patched(self, image, log_variance, color_weights, ycocg, use_uncertainty, eps_stab, delta, *a, **k):
    if delta <= 0.5 + 1e-6 or K <= 0:
        return orig(self, image, log_variance, color_weights, ycocg, use_uncertainty, eps_stab, delta, *a, **k)
    sigma = K * delta
    V, H, W = self.V, self.H, self.W
    im = image.numpy().reshape(V, H, W, 4)
    cov = im[..., 3]
    t = self.target.numpy().reshape(V, H, W, 3); m = self.mask.numpy().reshape(V, H, W)
    saved, savedm = self.target, self.mask
    if os.environ.get("BLUR_MODE") == "pre":
        f = lambda a: ndimage.gaussian_filter(a, (0, sigma, sigma) + ((0,) if a.ndim == 4 else ()), mode="constant")
        cb = f(cov)
        imb = np.concatenate([f(im[..., :3] * cov[..., None]), np.where(cb > 1e-3, 1.0, 0.0)[..., None]], -1).astype(np.float32)
        tb = f(t * m[..., None]).astype(np.float32)
        self.mask = wp.array(np.ones(V * H * W, np.float32), dtype=float, device=self.device)
    else:
        b = nblur(im[..., :3], cov, sigma)
        imb = np.concatenate([b, cov[..., None]], -1).astype(np.float32)
        tb = nblur(t, m, sigma).astype(np.float32)
    self.target = wp.array(tb.reshape(-1, 3), dtype=wp.vec3, device=self.device)
    try:
        return orig(self, wp.array(imb.reshape(-1, 4), dtype=wp.vec4, device=self.device), log_variance, color_weights, ycocg, use_uncertainty, eps_stab, delta, *a, **k)
    finally:
        self.target = saved; self.mask = savedm
dm.DeformationGrids.gauss_newton_step = patched
