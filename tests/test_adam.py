"""kernels/adam.py against warptex/reference/gradient.py (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels.adam import adam_step
from warptex.reference import gradient as R


@pytest.mark.parametrize("lo,hi", [(0.0, 1.0), (1.0, -1.0), (-1e30, 1e30)])
def test_adam_matches_reference(lo, hi, device, rng):
    n = 257
    p0 = rng.uniform(0.0, 1.0, n)
    p0[:4] = [0.0, 1.0, 0.001, 0.999]
    param = wp.array(p0.astype(np.float32), dtype=float, device=device)
    m = wp.zeros(n, dtype=float, device=device)
    v = wp.zeros(n, dtype=float, device=device)
    rp, rm, rv = p0.copy(), np.zeros(n), np.zeros(n)
    # float32-representable hyper-parameters: 1 - beta2 would otherwise differ by 1e-5 relative.
    lr, b1, b2, eps = (float(np.float32(x)) for x in (0.05, 0.9, 0.999, 1e-8))
    clamped = False
    for t in range(1, 8):
        g = rng.normal(0, 1, n) * rng.uniform(0.01, 10, n)
        g[:4] = [1.0, -1.0, 1.0, -1.0]  # push the end texels out of [0, 1]
        wp.launch(adam_step, dim=n, device=device,
                  inputs=[param, wp.array(g.astype(np.float32), dtype=float, device=device), m, v, lr, b1, b2,
                          eps, t, lo, hi])
        rp, rm, rv = R.adam(rp, g.astype(np.float32).astype(np.float64), rm, rv, lr, b1, b2, eps, t, lo, hi)
        np.testing.assert_allclose(param.numpy(), rp, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(m.numpy(), rm, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(v.numpy(), rv, rtol=1e-5, atol=1e-6)
        clamped |= bool((rp == 0.0).any())
    if lo <= hi and hi == 1.0:
        assert clamped and param.numpy().min() >= 0.0 and param.numpy().max() <= 1.0
    else:
        assert param.numpy().min() < 0.0 or param.numpy().max() > 1.0  # no clamp applied
