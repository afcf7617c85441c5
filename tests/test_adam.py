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


def test_pull_tells_a_steady_pull_from_a_settled_element(device):
    """warptex.adam.Adam.pull: |m_hat| / (sqrt(v_hat) + eps) from the moments, by hand. Over 200
    steps of a quadratic per element: at a rate too slow for its distance an element ends still
    pulled (0.8 -> 0.6 away: 0.88), at a fast one it settles at its minimum far below; an
    element held at its clamp by a gradient pushing outward counts 0, and so does every element
    before the first step."""
    from warptex.adam import Adam

    runs = {}
    for lr, start, goal in ((1e-3, [0.1, 1.0], [0.9, 2.0]), (3e-2, [0.5, 0.5], [0.9, 0.5])):
        goal = np.array(goal, np.float32)
        param = wp.array(np.array(start, np.float32), dtype=float, device=device)
        adam = Adam(param, lo=0.0, hi=1.0)
        assert (adam.pull() == 0).all()
        for _ in range(200):
            adam.step(wp.array(param.numpy() - goal, dtype=float, device=device), lr)
        m, v = adam.m.numpy() / (1 - 0.9 ** adam.t), adam.v.numpy() / (1 - 0.999 ** adam.t)
        runs[lr] = adam.pull(), np.abs(m) / (np.sqrt(v) + 1e-8), param.numpy()
    (slow, slow_hand, slow_p), (fast, fast_hand, _) = runs[1e-3], runs[3e-2]
    np.testing.assert_allclose(fast, fast_hand, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(slow[0], slow_hand[0], rtol=1e-5)
    assert slow_p[1] == 1.0 and slow_hand[1] > 0.9 and slow[1] == 0.0  # pinned at hi, pushed outward
    assert slow[0] > 0.6, slow  # still about 0.6 of the way to go
    assert fast[0] < 0.2 and fast[1] == 0.0, fast  # settled at its goal / at it from the start
