"""Adam state of one optimized quantity (a texture map, the uncertainty maps, the grids)."""
from __future__ import annotations

import numpy as np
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

    def pull(self) -> np.ndarray:
        """Per element |m_hat| / (sqrt(v_hat) + eps), numpy float64 (0 before the first step): the
        mean gradient of the last ~1 / (1 - beta1) steps against its RMS over the run's
        ~1 / (1 - beta2). Near 1 where the gradient still pulls the element one way as hard as it
        ever did (unfinished); small where it has fallen away or flips sign (settled). An element
        held at its clamp by a gradient pushing outward counts as settled (0): it cannot move. The
        numpy reference of kernels/untrusted_mask.untrusted_texels' test, which the fill runs."""
        if self.t == 0:
            return np.zeros(self.param.shape[0])
        m = self.m.numpy().astype(np.float64) / (1.0 - self.beta1 ** self.t)
        v = self.v.numpy().astype(np.float64) / (1.0 - self.beta2 ** self.t)
        pull = np.abs(m) / (np.sqrt(v) + self.eps)
        if self.lo <= self.hi:
            p = self.param.numpy()
            pinned = ((p <= self.lo) & (m > 0)) | ((p >= self.hi) & (m < 0))  # the step is -m
            pull[pinned] = 0.0
        return pull
