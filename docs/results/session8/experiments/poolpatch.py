# Experimental: pooled log-variance for the relative weights, computed on the host each step.
import os, numpy as np, warp as wp
from scipy import ndimage
from warptex import estimator as est
R = int(os.environ.get("POOL_R", "0")); MODE = os.environ.get("POOL_MODE", "lin")
orig = est.PixelLoss.evaluate
def evaluate(self, image, image_plus, image_minus, target, weight, log_variance, *a, **k):
    if R > 0 and self.relative:
        s = log_variance.numpy().reshape(self.V, self.H, self.W).astype(np.float64)
        w = (weight.numpy().reshape(self.V, self.H, self.W) > 0).astype(np.float64)
        size = (1, 2 * R + 1, 2 * R + 1)
        x = np.exp(s) if MODE == "lin" else s
        num = ndimage.uniform_filter(x * w, size, mode="constant"); den = ndimage.uniform_filter(w, size, mode="constant")
        pooled = np.where(den > 0, num / np.maximum(den, 1e-12), x)
        if MODE == "lin": pooled = np.log(np.maximum(pooled, 1e-30))
        if self.pooled is None: self.pooled = wp.zeros(self.V * self.H * self.W, dtype=float, device=self.device)
        self.pooled.assign(pooled.astype(np.float32).reshape(-1))
    return orig(self, image, image_plus, image_minus, target, weight, log_variance, *a, **k)
est.PixelLoss.evaluate = evaluate
