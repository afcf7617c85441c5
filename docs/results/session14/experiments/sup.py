"""Prototype: scale each texel's Adam step by its inlier support (host-side, CPU only).
Env SUP=quantile for normalization (e.g. 0.9; unset = off), SUPPOW=k exponent, SUPMIN=floor."""
import os, copy
import numpy as np
import warp as wp
from warptex import estimator as E, optimize as O, adam as A

Q = os.environ.get("SUP")
POW = float(os.environ.get("SUPPOW", "1"))
state = {}
if Q is not None:
    Q = float(Q)
    orig_eval = E.PixelLoss.evaluate
    def evaluate(self, image, image_plus, image_minus, target, weight, log_variance, color_weights, ycocg,
                 use_uncertainty, *a, **k):
        state["u"] = None
        if use_uncertainty and self.relative and log_variance is not None:
            s = log_variance.numpy(); w = weight.numpy(); ref = self.s_reference.numpy()
            HW = self.H * self.W
            u = w * np.minimum(1.0, np.exp(np.repeat(ref, HW) - s))
            state["u"] = wp.array(u.astype(np.float32), dtype=float, device=weight.device)
        return orig_eval(self, image, image_plus, image_minus, target, weight, log_variance, color_weights, ycocg,
                         use_uncertainty, *a, **k)
    E.PixelLoss.evaluate = evaluate
    orig_grad = E.FiniteDifferenceEstimator.texture_gradient
    def texture_gradient(self, name, response, weight, seed, step, map_id):
        g = orig_grad(self, name, response, weight, seed, step, map_id)
        state["scale"] = None
        u = state.get("u")
        if u is None:
            return g
        t = self.maps[name]
        sh = getattr(t, "_shadow", None)
        if sh is None:
            sh = copy.copy(t)
            for attr in ("texel_weight", "grad", "grad_weight"):
                setattr(sh, attr, wp.zeros_like(getattr(t, attr)))
            sh.accumulator = wp.zeros_like(t.accumulator)
            n = t.texel_weight.shape[0]
            sh.texel_response = sh.accumulator[:n]; sh.parent_response = sh.accumulator[n:]
            t._shadow = sh
        self._general_scatter(sh, self._lod(name, t), u, u, seed, step, map_id)
        wu = sh.grad_weight.numpy(); w0 = t.grad_weight.numpy()
        seen = w0 > self.min_weight
        sup = np.where(seen, wu / np.maximum(w0, 1e-12), 1.0)
        q = np.quantile(sup[seen], Q) if seen.any() else 1.0
        sc = np.clip(sup / max(q, 1e-12), 0.0, 1.0) ** POW
        state["scale"] = (g, sc.astype(np.float32)); state["sup"] = sup.copy(); state["w0"] = w0.copy()
        if step % 50 == 0 and os.environ.get("SUPDBG"): print("DBG", step, name, round(float(q),4), np.round(np.quantile(sc[seen], [0.05,0.25,0.5,0.75]),3), float((sc[seen]<0.1).mean()), flush=True)
        return g
    E.FiniteDifferenceEstimator.texture_gradient = texture_gradient
    orig_step = A.Adam.step
    def step(self, grad, lr):
        sc = state.get("scale")
        if sc is None or sc[0] is not grad:
            return orig_step(self, grad, lr)
        state["scale"] = None
        self.t += 1
        p, m, v, g = self.param.numpy(), self.m.numpy(), self.v.numpy(), grad.numpy()
        C = p.size // sc[1].size
        m[:] = self.beta1 * m + (1 - self.beta1) * g
        v[:] = self.beta2 * v + (1 - self.beta2) * g * g
        mh = m / (1 - self.beta1 ** self.t); vh = v / (1 - self.beta2 ** self.t)
        p[:] = p - lr * np.repeat(sc[1], C) * mh / (np.sqrt(vh) + self.eps)
        if self.lo <= self.hi:
            np.clip(p, self.lo, self.hi, out=p)
    A.Adam.step = step
    O.Adam = A.Adam
exec(open("/work/main/docs/results/session13/experiments/hx.py").read().replace('tag = f"', 'tag = f"SUP={Q} POW={POW} '))
