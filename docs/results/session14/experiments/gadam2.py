"""Prototype: texture Adam with a second moment pooled over the whole map (per channel), env
ADAMG=mean|max|p90; unset = the stock per-texel Adam."""
import os
import numpy as np
from warptex import adam as A, optimize as O
MODE = os.environ.get("ADAMG")
if MODE:
    orig = A.Adam.step
    def step(self, grad, lr):
        if not (self.lo <= self.hi):  # texture maps are the clamped ones
            return orig(self, grad, lr)
        self.t += 1
        p, m, v, g = self.param.numpy(), self.m.numpy(), self.v.numpy(), grad.numpy()
        m[:] = self.beta1 * m + (1 - self.beta1) * g
        v[:] = self.beta2 * v + (1 - self.beta2) * g * g
        mh = m / (1 - self.beta1 ** self.t); vh = v / (1 - self.beta2 ** self.t)
        nz = vh > 0
        if MODE == "mean": d = np.sqrt(vh[nz].mean()) if nz.any() else 1.0
        elif MODE == "p90": d = np.sqrt(np.quantile(vh[nz], 0.9)) if nz.any() else 1.0
        elif MODE.startswith("mix"):  # per-texel denominator, floored at a fraction of the map's RMS
            f = float(MODE[3:]); d = np.maximum(np.sqrt(vh), f * (np.sqrt(vh[nz].mean()) if nz.any() else 1.0))
        p[:] = p - lr * mh / (d + self.eps)
        np.clip(p, self.lo, self.hi, out=p)
    A.Adam.step = step
exec(open(os.environ.get("DRIVER", "/work/main/docs/results/session13/experiments/hx.py")).read())
