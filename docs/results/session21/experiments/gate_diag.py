"""Diagnostic: per refit, each view's residual energy under its applied (gauged) colour map over
the energy under the identity, from the refit's own moments. usage: python gate_diag.py ASSET CASE
(cases as hx.py: clean | exposure | hue | stdcexposure0 | std0 ...)"""
import os, sys, json
import numpy as np
import warptex.colour as C
from warptex.kernels import colour as kernels

log = []
orig = C.ViewColourTransforms.refit
def refit(self, warped, image, weight, log_variance, log_scale, use_uncertainty):
    orig(self, warped, image, weight, log_variance, log_scale, use_uncertainty)
    m = self._moments.numpy().reshape(self.V, kernels.MOMENTS).astype(np.float64)
    # self.current is the new gauged map; moments were of targets through the previous maps
    prev = getattr(self, "_prev", np.repeat(C._IDENTITY[None], self.V, 0))
    mu = C.untransform_moments(m, prev)
    e_id = C.residual_energy(mu, np.repeat(C._IDENTITY[None], self.V, 0))
    e_map = C.residual_energy(mu, self.current)
    log.append((e_map / np.maximum(e_id, 1e-30), np.abs(self.current - C._IDENTITY).max((1, 2))))
    self._prev = self.current.copy()
C.ViewColourTransforms.refit = refit
sys.argv = [sys.argv[0], sys.argv[1], "multiphase", os.environ.get("OV", "{}")] + sys.argv[2:]
exec(open(os.path.join(os.path.dirname(__file__), "hx.py")).read())
for i, (r, d) in enumerate(log):
    if i % 4 == 0 or i == len(log) - 1:
        print(f"refit {i:2d} ratio " + " ".join(f"{x:.3f}" for x in r) + " | dev " + " ".join(f"{x:.3f}" for x in d))
