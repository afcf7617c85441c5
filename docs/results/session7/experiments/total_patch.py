"""Experiments on the colour refit: TOTAL_LAM=x refits the total map (shrunk to identity by x);
COLOUR_NOU=1 drops the 1/sigma^2 weights from the colour fit."""
import os, numpy as np
import warp as wp
import warptex.colour as col
from warptex.estimator import threads_per_view
LAM = float(os.environ.get("TOTAL_LAM", "0"))
NOU = bool(os.environ.get("COLOUR_NOU"))
OFF = float(os.environ.get("OFF_LAM", "0"))
SEL = float(os.environ.get("SEL", "0"))
def solve_rows(moments, lam_diag, lam_off):
    V = moments.shape[0]; out = np.repeat(np.eye(3, 4)[None], V, 0); iu = np.triu_indices(4)
    for v in range(V):
        xx = np.zeros((4, 4)); xx[iu] = moments[v, :10]; xx = xx + np.triu(xx, 1).T
        xy = moments[v, 10:].reshape(4, 3); n = xx[3, 3]
        if not n > 0: continue
        for r in range(3):
            d = np.full(3, lam_off * n); d[r] = lam_diag * n
            tgt = np.zeros(3); tgt[r] = lam_diag * n
            out[v, r, :3] = np.linalg.solve(xx[:3, :3] + np.diag(d), xy[:3, r] + tgt)
    return out
orig = col.ViewColourTransforms.refit
def refit(self, warped, image, weight, log_variance, log_scale, use_uncertainty):
    if NOU: use_uncertainty = False
    if not LAM:
        return orig(self, warped, image, weight, log_variance, log_scale, use_uncertainty)
    self._moments.zero_()
    self._scale.assign(np.asarray(log_scale, np.float32))
    threads = threads_per_view(self.pixels_per_view)
    wp.launch(col.kernels.colour_moments, dim=self.V * threads, device=self.device,
              inputs=[warped, image, weight, log_variance, self._scale, int(bool(use_uncertainty)), self.pixels_per_view, threads],
              outputs=[self._moments])
    mom = self._moments.numpy().reshape(self.V, col.kernels.MOMENTS).astype(np.float64)
    iu = np.triu_indices(4)
    raw = np.zeros_like(mom)
    for v in range(self.V):
        xx = np.zeros((4, 4)); xx[iu] = mom[v, :10]; xx = xx + np.triu(xx, 1).T
        xy = mom[v, 10:].reshape(4, 3)
        h = np.eye(4); h[:3] = self.current[v]
        hi = np.linalg.inv(h)
        raw[v, :10] = (hi @ xx @ hi.T)[iu]; raw[v, 10:] = (hi @ xy).reshape(-1)
    total = solve_rows(raw, LAM, OFF) if OFF else col.solve_transforms(raw, LAM, self.offset)
    if SEL:
        diag = solve_rows(raw, LAM, 1e3)
        tp = warped.numpy().reshape(self.V, -1, 3).astype(np.float64)
        im = image.numpy().reshape(self.V, -1, 4)[..., :3].astype(np.float64)
        w = weight.numpy().reshape(self.V, -1).astype(np.float64)
        if use_uncertainty: w = w * np.exp(-log_variance.numpy().reshape(self.V, -1))
        c2 = np.exp(np.asarray(log_scale, np.float64))[:, None]
        w = w / (1 + ((im - tp) ** 2).sum(-1) / c2)
        for v in range(self.V):
            t0 = np.linalg.solve(self.current[v][:, :3], tp[v].T).T
            ef = (w[v] * ((t0 @ total[v][:, :3].T - im[v]) ** 2).sum(-1)).sum()
            ed = (w[v] * ((t0 @ diag[v][:, :3].T - im[v]) ** 2).sum(-1)).sum()
            if not ef < (1 - SEL) * ed:
                total[v] = diag[v]
    sv = np.linalg.svd(total[:, :, :3], compute_uv=False)
    bad = (sv.max(1) > 4.0) | (sv.min(1) < 0.25) | ~np.isfinite(sv).all(1)
    total[bad] = self.current[bad]
    g = col.median_gauge(total)
    if os.environ.get("POST_GUARD"):
        sv = np.linalg.svd(g[:, :, :3], compute_uv=False)
        bad = (sv.max(1) > 4.0) | (sv.min(1) < 0.25) | ~np.isfinite(sv).all(1)
        g[bad] = self.current[bad]
    self.current = g
    self.transforms.assign(self.current.reshape(-1).astype(np.float32))
col.ViewColourTransforms.refit = refit
