"""kernels/robust.py funcs against warptex/reference/robust.py, and their analytic derivatives
against central finite differences of robust_loss (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels import robust as K
from warptex.reference import robust as R


@wp.kernel(enable_backward=False)
def _robust_kernel(e: wp.array(dtype=wp.vec3), s: wp.array(dtype=float), w: wp.vec3, ycocg: int,
                   use_uncertainty: int, eps_stab: float, loss: wp.array(dtype=float),
                   grad_e: wp.array(dtype=wp.vec3), grad_s: wp.array(dtype=float), ycocg_out: wp.array(dtype=wp.vec3),
                   transpose_out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    loss[i] = K.robust_loss(e[i], s[i], w, ycocg, use_uncertainty, eps_stab)
    grad_e[i] = K.robust_loss_grad_e(e[i], s[i], w, ycocg, use_uncertainty, eps_stab)
    grad_s[i] = K.robust_loss_grad_s(e[i], s[i], w, ycocg, eps_stab)
    ycocg_out[i] = K.to_ycocg(e[i])
    transpose_out[i] = K.from_ycocg_transpose(e[i])


def _run(e, s, w, ycocg, use_unc, eps_stab, device):
    n = len(e)
    outs = [wp.zeros(n, dtype=t, device=device) for t in (float, wp.vec3, float, wp.vec3, wp.vec3)]
    wp.launch(_robust_kernel, dim=n, device=device,
              inputs=[wp.array(e.astype(np.float32), dtype=wp.vec3, device=device),
                      wp.array(s.astype(np.float32), dtype=float, device=device), wp.vec3(*w), ycocg, use_unc,
                      eps_stab], outputs=outs)
    return [o.numpy().astype(np.float64) for o in outs]


@pytest.mark.parametrize("ycocg,w", [(1, (0.1, 1.0, 1.0)), (0, (1.0, 0.5, 2.0))])
@pytest.mark.parametrize("use_uncertainty", [0, 1])
def test_robust_funcs_match_reference(ycocg, w, use_uncertainty, device, rng):
    e = rng.normal(0, 0.5, (200, 3)).astype(np.float32).astype(np.float64)
    s = rng.normal(-1, 1.5, 200).astype(np.float32).astype(np.float64)
    eps_stab = 1e-4
    loss, ge, gs, yc, tr = _run(e, s, w, ycocg, use_uncertainty, eps_stab, device)
    np.testing.assert_allclose(loss, R.robust_loss(e, s, w, ycocg, use_uncertainty, eps_stab), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(ge, R.robust_loss_grad_e(e, s, w, ycocg, use_uncertainty, eps_stab), rtol=1e-5,
                               atol=1e-6)
    np.testing.assert_allclose(gs, R.robust_loss_grad_s(e, s, w, ycocg, eps_stab), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(yc, e @ R.YCOCG.T, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(tr, e @ R.YCOCG, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("ycocg,w", [(1, (0.1, 1.0, 1.0)), (0, (1.0, 0.5, 2.0))])
@pytest.mark.parametrize("use_uncertainty", [0, 1])
def test_robust_grads_match_finite_differences(ycocg, w, use_uncertainty, device, rng):
    """The analytic dL/de and dL/ds of the Warp funcs are the slopes of the Warp robust_loss."""
    n = 100
    e = rng.normal(0, 0.5, (n, 3))
    s = rng.normal(-1, 1.0, n)
    eps_stab, h = 1e-2, 1e-2  # float32 loss: a larger step keeps the rounding error below 1e-4
    _, ge, gs, _, _ = _run(e, s, w, ycocg, use_uncertainty, eps_stab, device)
    fd_e = np.zeros((n, 3))
    for c in range(3):
        d = np.zeros(3)
        d[c] = h
        fd_e[:, c] = (_run(e + d, s, w, ycocg, use_uncertainty, eps_stab, device)[0]
                      - _run(e - d, s, w, ycocg, use_uncertainty, eps_stab, device)[0]) / (2 * h)
    scale = np.abs(ge).max()
    np.testing.assert_allclose(ge, fd_e, rtol=1e-3, atol=1e-3 * scale)
    fd_s = (_run(e, s + h, w, ycocg, 1, eps_stab, device)[0] - _run(e, s - h, w, ycocg, 1, eps_stab, device)[0]) / (2 * h)
    np.testing.assert_allclose(gs, fd_s, rtol=1e-3, atol=1e-3)
