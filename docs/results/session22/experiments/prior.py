"""Experiment hook (imported by multi.py when PRIOR_S0 is set): each colour refit pulls every
view's map toward where the maps started (identity, or the overlap start) with a strength that
falls linearly from PRIOR_S0 (per unit of pixel weight, as colour_shrinkage) at the first refit to
colour_shrinkage at PRIOR_END (fraction of the run, default 0.5): while the texture is still far
off, a view's map would otherwise take up the texture's remaining error in that view."""
import os
import numpy as np
import warptex.colour as C

S0 = float(os.environ["PRIOR_S0"])
END = float(os.environ.get("PRIOR_END", "0.5"))
STEPS, EVERY, START = 400, 10, 0.05
_orig_init, _orig_start, _orig_refit = C.ViewColourTransforms.__init__, C.ViewColourTransforms.start_from, C.ViewColourTransforms.refit


def init(self, *a, **k):
    _orig_init(self, *a, **k)
    self._centre = self.current.copy()
    self._refits = 0


def start_from(self, transforms):
    _orig_start(self, transforms)
    self._centre = self.current.copy()


def solve_toward(moments, shrinkage, offset, cross_shrinkage, centre):
    cross = shrinkage if cross_shrinkage is None else cross_shrinkage
    V = moments.shape[0]
    out = np.repeat(C._IDENTITY[None], V, 0)
    k = 4 if offset else 3
    xx, xy, _ = C._unpack(moments)
    n = xx[:, 3, 3]
    pull = np.full((3, k), cross)
    pull[np.arange(3), np.arange(3)] = shrinkage
    pull = n[:, None, None] * pull[None]
    systems = xx[:, None, :k, :k] + pull[..., None] * np.eye(k)
    rhs = np.swapaxes(xy[:, :k, :3], 1, 2).copy() + pull * centre[:, :, :k]
    fitted = n > 0
    out[fitted, :, :k] = np.linalg.solve(systems[fitted], rhs[fitted][..., None])[..., 0]
    return out


def refit(self, warped, image, weight, log_variance, log_scale, use_uncertainty):
    frac = (START * STEPS + self._refits * EVERY) / STEPS
    self._refits += 1
    s = self.shrinkage + max(0.0, 1.0 - (frac - START) / max(END - START, 1e-9)) * S0
    self._moments.zero_()
    self._scale.assign(np.asarray(log_scale, np.float32))
    threads = C.threads_per_view(self.pixels_per_view)
    C.wp.launch(C.kernels.colour_moments, dim=self.V * threads, device=self.device,
                inputs=[warped, image, weight, log_variance, self._scale, int(bool(use_uncertainty)),
                        self.pixels_per_view, threads], outputs=[self._moments])
    moments = C.untransform_moments(self._moments.numpy().reshape(self.V, C.kernels.MOMENTS).astype(np.float64), self.current)
    full = solve_toward(moments, s, self.offset, self.cross_shrinkage + s, self._centre)
    diagonal = solve_toward(moments, s, self.offset, 1e6, self._centre)
    keep = C.residual_energy(moments, full) < (1.0 - self.min_cross_gain) * C.residual_energy(moments, diagonal)
    fitted = np.where(keep[:, None, None], full, diagonal)
    fitted = np.where(C.plausible(fitted)[:, None, None], fitted, self.current)
    self.current = C.median_gauge(fitted)
    self.transforms.assign(self.current.reshape(-1).astype(np.float32))


C.ViewColourTransforms.__init__ = init
C.ViewColourTransforms.start_from = start_from
C.ViewColourTransforms.refit = refit
