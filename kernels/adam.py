"""Flat Adam update with an optional box clamp, shared by texture maps, uncertainty maps and
deformation grids (docs/method.md, step 5)."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def adam_step(
    param: wp.array(dtype=float),  # [n] updated in place
    grad: wp.array(dtype=float),  # [n]
    m: wp.array(dtype=float),  # [n] first moment, updated in place (start at 0)
    v: wp.array(dtype=float),  # [n] second moment, updated in place (start at 0)
    lr: float,
    beta1: float,
    beta2: float,
    eps: float,
    t: int,  # 1-based step count, for the bias correction
    lo: float,  # clamp to [lo, hi] after the update; lo > hi means no clamp
    hi: float,
    agreement_sum: wp.array(dtype=float),  # [n] sum_p c_p of the evidence (power > 0 only)
    agreement_spread: wp.array(dtype=float),  # [n] sum_p |c_p|, same weights (power > 0 only)
    power: float,  # 0: a plain Adam step
):
    """Launch dim = n. param -= a * lr * m_hat / (sqrt(v_hat) + eps), m_hat = m / (1 - beta1^t),
    v_hat = v / (1 - beta2^t); then clamp when lo <= hi (textures keep their valid range).
    a = 1, or with power > 0 the agreement of the element's evidence, (|sum| / spread)^power
    (1 where spread is 0): the moments see the whole gradient, only the step is scaled."""
    i = wp.tid()
    g = grad[i]
    mi = beta1 * m[i] + (1.0 - beta1) * g
    vi = beta2 * v[i] + (1.0 - beta2) * g * g
    m[i] = mi
    v[i] = vi
    m_hat = mi / (1.0 - wp.pow(beta1, float(t)))
    v_hat = vi / (1.0 - wp.pow(beta2, float(t)))
    a = float(1.0)
    if power > 0.0:
        spread = wp.abs(agreement_spread[i])
        if spread > 0.0:
            a = wp.pow(wp.min(wp.abs(agreement_sum[i]) / spread, 1.0), power)
    p = param[i] - a * lr * m_hat / (wp.sqrt(v_hat) + eps)
    if lo <= hi:
        p = wp.clamp(p, lo, hi)
    param[i] = p
