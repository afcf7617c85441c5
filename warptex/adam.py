"""Adam state of one optimized quantity (a texture map, the uncertainty maps, the grids)."""
from __future__ import annotations

import warp as wp

from .kernels.adam import adam_step


class Adam:
    """Adam over a flat float32 Warp array, updated in place; optional clamp to [lo, hi]."""

    def __init__(self, param: wp.array, beta1=0.9, beta2=0.999, eps=1e-8, lo: float = 1.0, hi: float = -1.0):
        self.param = param
        self.m = wp.zeros_like(param)
        self.v = wp.zeros_like(param)
        self.beta1, self.beta2, self.eps = float(beta1), float(beta2), float(eps)
        self.lo, self.hi = float(lo), float(hi)  # lo > hi: no clamp
        self.t = 0

    def step(self, grad: wp.array, lr: float, agreement=None, power: float = 0.0) -> None:
        """One step; `agreement` = (sum, spread) of the evidence per element with `power` > 0
        scales each element's step by (|sum| / spread)^power (kernels/adam.py)."""
        self.t += 1
        if agreement is None or power <= 0:
            agreement, power = (grad, grad), 0.0  # not read by the kernel
        wp.launch(adam_step, dim=self.param.shape[0], device=self.param.device,
                  inputs=[self.param, grad, self.m, self.v, float(lr), self.beta1, self.beta2, self.eps,
                          self.t, self.lo, self.hi, *agreement, float(power)])
