"""kernels/perturb.py against warptex/reference/gradient.py (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels import perturb as K
from warptex.reference import gradient as R


@wp.kernel(enable_backward=False)
def _rademacher_kernel(seed: wp.array(dtype=int), step: wp.array(dtype=int), map_id: wp.array(dtype=int),
                       index: wp.array(dtype=int), out: wp.array(dtype=float)):
    i = wp.tid()
    out[i] = K.rademacher(seed[i], step[i], map_id[i], index[i])


def _signs(seed, step, map_id, index, device):
    args = [wp.array(np.broadcast_to(a, index.shape).astype(np.int32), dtype=int, device=device)
            for a in (seed, step, map_id, index)]
    out = wp.zeros(index.size, dtype=float, device=device)
    wp.launch(_rademacher_kernel, dim=index.size, inputs=args, outputs=[out], device=device)
    return out.numpy()


def test_rademacher_bit_exact(device, rng):
    n = 4096
    seed = rng.integers(0, 2**31 - 1, n)
    step = rng.integers(0, 100000, n)
    map_id = rng.integers(0, 8, n)
    index = rng.integers(0, 2**31 - 1, n)
    index[:16] = np.arange(16)
    got = _signs(seed, step, map_id, index, device)
    np.testing.assert_array_equal(got, R.rademacher(seed, step, map_id, index))
    assert set(np.unique(got)) == {-1.0, 1.0}


def test_rademacher_statistics(device):
    """Mean ~0 and no correlation across neighbouring texels, steps, maps and seeds."""
    n_idx, n_step = 4096, 64
    index = np.tile(np.arange(n_idx), n_step)
    step = np.repeat(np.arange(n_step), n_idx)
    z = _signs(0, step, 0, index, device).reshape(n_step, n_idx)
    n = z.size
    bound = 5.0 / np.sqrt(n)  # 5 sigma of a mean of n independent signs
    assert abs(z.mean()) < bound
    assert abs((z[:, 1:] * z[:, :-1]).mean()) < bound  # texel t vs t + 1
    assert abs((z[:, 3:] * z[:, :-3]).mean()) < bound  # channel c vs the same channel of the next RGB texel
    assert abs((z[1:] * z[:-1]).mean()) < bound  # step vs step + 1
    assert abs((z[1:, :-1] * z[:-1, 1:]).mean()) < bound  # (step + 1, t) vs (step, t + 1)
    other_map = _signs(0, step, 1, index, device).reshape(n_step, n_idx)
    other_seed = _signs(1, step, 0, index, device).reshape(n_step, n_idx)
    assert abs((z * other_map).mean()) < bound
    assert abs((z * other_seed).mean()) < bound
    # Per-texel means over steps look like independent coin flips (no stuck texels).
    per_texel = z.mean(0)
    assert abs(per_texel.std() - 1 / np.sqrt(n_step)) < 0.1 / np.sqrt(n_step)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_perturb_matches_reference(sign, device, rng):
    texels = rng.random(300).astype(np.float32)
    texels[:5] = [0.0, 1.0, 0.0, 1.0, 0.5]  # at the range ends: no clamp
    out = wp.zeros(300, dtype=float, device=device)
    wp.launch(K.perturb, dim=300, device=device,
              inputs=[wp.array(texels, dtype=float, device=device), 11, 5, 1, 1e-3, sign], outputs=[out])
    expect = R.perturb(texels, 11, 5, 1, 1e-3, sign)
    np.testing.assert_allclose(out.numpy(), expect, rtol=0, atol=1e-7)
    assert np.allclose(np.abs(out.numpy() - texels), 1e-3, atol=1e-6)
