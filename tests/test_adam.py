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
                          eps, t, lo, hi, param, param, 0.0])
        rp, rm, rv = R.adam(rp, g.astype(np.float32).astype(np.float64), rm, rv, lr, b1, b2, eps, t, lo, hi)
        np.testing.assert_allclose(param.numpy(), rp, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(m.numpy(), rm, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(v.numpy(), rv, rtol=1e-5, atol=1e-6)
        clamped |= bool((rp == 0.0).any())
    if lo <= hi and hi == 1.0:
        assert clamped and param.numpy().min() >= 0.0 and param.numpy().max() <= 1.0
    else:
        assert param.numpy().min() < 0.0 or param.numpy().max() > 1.0  # no clamp applied


@pytest.mark.parametrize("power", [1.0, 2.0])
def test_adam_agreement_scales_the_step_only(power, device, rng):
    """With (sum, spread) and a power, each element's step is (|sum| / spread)^power of Adam's
    (1 where spread is 0, at most 1), and the moments are Adam's own."""
    n = 129
    p0 = rng.uniform(0.2, 0.8, n)
    param = wp.array(p0.astype(np.float32), dtype=float, device=device)
    m = wp.zeros(n, dtype=float, device=device)
    v = wp.zeros(n, dtype=float, device=device)
    rp, rm, rv = p0.copy(), np.zeros(n), np.zeros(n)
    lr, b1, b2, eps = (float(np.float32(x)) for x in (0.05, 0.9, 0.999, 1e-8))
    f32 = lambda a: wp.array(a, dtype=float, device=device)  # noqa: E731
    for t in range(1, 6):
        g = rng.normal(0, 1, n).astype(np.float32)
        spread = (np.abs(g) * rng.uniform(1.0, 20.0, n)).astype(np.float32)
        spread[:5] = 0.0  # unseen: a plain step
        spread[5:9] = np.abs(g[5:9]) * 0.5  # rounding above 1 is held at 1
        wp.launch(adam_step, dim=n, device=device,
                  inputs=[param, f32(g), m, v, lr, b1, b2, eps, t, 0.0, 1.0, f32(g), f32(spread), power])
        rp, rm, rv = R.adam(rp, g.astype(np.float64), rm, rv, lr, b1, b2, eps, t, 0.0, 1.0, g.astype(np.float64),
                            spread.astype(np.float64), power)
        np.testing.assert_allclose(param.numpy(), rp, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(m.numpy(), rm, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(v.numpy(), rv, rtol=1e-5, atol=1e-6)
    # The scaled steps are smaller than Adam's own from the same state, the unseen ones equal.
    plain = wp.array(p0.astype(np.float32), dtype=float, device=device)
    m2, v2 = wp.zeros(n, dtype=float, device=device), wp.zeros(n, dtype=float, device=device)
    scaled = wp.array(p0.astype(np.float32), dtype=float, device=device)
    m3, v3 = wp.zeros(n, dtype=float, device=device), wp.zeros(n, dtype=float, device=device)
    g = np.ones(n, np.float32)
    spread = np.full(n, 4.0, np.float32)
    spread[:5] = 0.0
    wp.launch(adam_step, dim=n, device=device, inputs=[plain, f32(g), m2, v2, lr, b1, b2, eps, 1, 0.0, 1.0,
                                                        f32(g), f32(g), 0.0])
    wp.launch(adam_step, dim=n, device=device, inputs=[scaled, f32(g), m3, v3, lr, b1, b2, eps, 1, 0.0, 1.0,
                                                        f32(g), f32(spread), power])
    d_plain, d_scaled = p0 - plain.numpy(), p0 - scaled.numpy()
    np.testing.assert_allclose(d_scaled[:5], d_plain[:5], rtol=1e-6)
    np.testing.assert_allclose(d_scaled[5:], d_plain[5:] * 0.25 ** power, rtol=1e-4)
