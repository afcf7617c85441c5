"""kernels/loss.py against warptex/reference/gradient.py (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels import loss as K
from warptex.reference import gradient as R

V, H, W = 3, 5, 7
P = V * H * W


def _inputs(rng):
    image = rng.uniform(0, 1, (P, 4)).astype(np.float32)
    image_plus = (image + rng.normal(0, 1e-3, (P, 4))).astype(np.float32)
    image_minus = (image - rng.normal(0, 1e-3, (P, 4))).astype(np.float32)
    target = rng.uniform(0, 1, (P, 3)).astype(np.float32)
    weight = rng.uniform(0, 1, P).astype(np.float32)
    weight[rng.random(P) < 0.2] = 0.0
    s = rng.normal(-1, 1, P).astype(np.float32)
    return image, image_plus, image_minus, target, weight, s


@pytest.mark.parametrize("ycocg,colour_w", [(1, (0.1, 1.0, 1.0)), (0, (1.0, 1.0, 1.0))])
@pytest.mark.parametrize("use_uncertainty", [0, 1])
@pytest.mark.parametrize("central", [0, 1])
def test_pixel_loss_matches_reference(ycocg, colour_w, use_uncertainty, central, device, rng):
    image, image_plus, image_minus, target, weight, s = _inputs(rng)
    eps, eps_stab = 1e-3, 1e-4
    arr = lambda a, t: wp.array(a, dtype=t, device=device)  # noqa: E731
    out = [wp.zeros(P, dtype=float, device=device) for _ in range(3)]
    wp.launch(K.pixel_loss, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(image_plus, wp.vec4), arr(image_minus, wp.vec4), arr(target, wp.vec3),
                      arr(weight, float), arr(s, float), wp.vec3(*colour_w), ycocg, use_uncertainty, eps_stab, eps,
                      central], outputs=out)
    expect = R.pixel_loss(image, image_plus, image_minus, target, weight, s, colour_w, ycocg, use_uncertainty,
                          eps_stab, eps, central)
    for got, exp in zip(out, expect):
        # The response divides an O(1e-3) float32 difference by eps: its error is absolute in I.
        np.testing.assert_allclose(got.numpy(), exp, rtol=1e-5, atol=1e-5 * np.abs(exp).max())
    off = weight == 0
    assert not out[0].numpy()[off].any() and not out[1].numpy()[off].any() and not out[2].numpy()[off].any()
    if not use_uncertainty:
        assert not out[2].numpy().any()

    view_loss = wp.zeros(V, dtype=float, device=device)
    view_weight = wp.zeros(V, dtype=float, device=device)
    threads = 8  # fewer threads than pixels per view, and not a divisor: exercises the stride loop
    wp.launch(K.view_sums, dim=V * threads, device=device, inputs=[out[0], arr(weight, float), H * W, threads],
              outputs=[view_loss, view_weight])
    rl, rw = R.view_sums(out[0].numpy(), weight, V)
    np.testing.assert_allclose(view_loss.numpy(), rl, rtol=1e-5)
    np.testing.assert_allclose(view_weight.numpy(), rw, rtol=1e-5)


@pytest.mark.parametrize("update", [0, 1])
@pytest.mark.parametrize("central", [0, 1])
def test_pixel_loss_update_is_loss_then_adam(update, central, device, rng):
    """The fused kernel = pixel_loss, then adam_step on s with its grad_log_variance (pixels of
    weight 0 excepted: their s and moments stay)."""
    image, image_plus, image_minus, target, weight, s = _inputs(rng)
    eps, eps_stab, colour_w = 1e-3, 1e-4, (0.1, 1.0, 1.0)
    lr, b1, b2, adam_eps, t = 3e-2, 0.9, 0.999, 1e-8, 3
    m0 = rng.normal(0, 1e-2, P).astype(np.float32)
    v0 = rng.uniform(0, 1e-3, P).astype(np.float32)
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    s_arr, m_arr, v_arr = arr(s, float), arr(m0, float), arr(v0, float)
    loss, response = wp.zeros(P, dtype=float, device=device), wp.zeros(P, dtype=float, device=device)
    wp.launch(K.pixel_loss_update, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(image_plus, wp.vec4), arr(image_minus, wp.vec4), arr(target, wp.vec3),
                      arr(weight, float), s_arr, m_arr, v_arr, wp.vec3(*colour_w), 1, 1, eps_stab, eps, central,
                      update, lr, b1, b2, adam_eps, 1 - b1**t, 1 - b2**t, 1, arr(np.zeros(V, np.float32), float),
                      H * W, 0, 0, *_no_censor(device)], outputs=[loss, response, wp.zeros(1, dtype=wp.vec3, device=device)])
    exp_loss, exp_d, exp_ds = R.pixel_loss(image, image_plus, image_minus, target, weight, s, colour_w, 1, 1,
                                           eps_stab, eps, central)
    np.testing.assert_allclose(loss.numpy(), exp_loss, rtol=1e-5, atol=1e-5 * np.abs(exp_loss).max())
    np.testing.assert_allclose(response.numpy(), exp_d, rtol=1e-5, atol=1e-5 * np.abs(exp_d).max())
    exp_s, exp_m, exp_v = s.copy(), m0.copy(), v0.copy()
    if update:
        on = weight > 0
        ps, pm, pv = R.adam(s, exp_ds, m0, v0, lr, b1, b2, adam_eps, t, 1.0, -1.0)
        exp_s[on], exp_m[on], exp_v[on] = ps[on], pm[on], pv[on]
        assert np.abs(exp_s - s).max() > 1e-3  # the step moved s
    np.testing.assert_allclose(s_arr.numpy(), exp_s, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(m_arr.numpy(), exp_m, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(v_arr.numpy(), exp_v, rtol=1e-4, atol=1e-9)


@pytest.mark.parametrize("channel_response", [1, 2])
def test_channel_responses(channel_response, device, rng):
    """The sampled estimator's responses (kernels/sampled.py): per channel w g_c dI_c, or the
    summed d_p in all three channels; zero where the weight is."""
    image, image_plus, image_minus, target, weight, s = _inputs(rng)
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    zeros = lambda: arr(np.zeros(P, np.float32), float)  # noqa: E731
    response3 = wp.zeros(P, dtype=wp.vec3, device=device)
    colour_w = (0.1, 1.0, 1.0)
    wp.launch(K.pixel_loss_update, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(image_plus, wp.vec4), arr(image_minus, wp.vec4), arr(target, wp.vec3),
                      arr(weight, float), arr(s, float), zeros(), zeros(), wp.vec3(*colour_w), 1, 0, 1e-6, 1e-3, 0,
                      0, 0.0, 0.9, 0.999, 1e-8, 1.0, 1.0, 0, zeros(), H * W, 0, channel_response, *_no_censor(device)],
              outputs=[zeros(), zeros(), response3])
    _, per_channel, _ = R.pixel_loss(image, image_plus, image_minus, target, weight, s, colour_w, 1, 0, 1e-6, 1e-3, 0,
                                     per_channel=True)
    expect = per_channel if channel_response == 1 else np.repeat(per_channel.sum(-1, keepdims=True), 3, 1)
    got = response3.numpy()
    np.testing.assert_allclose(got, expect, rtol=1e-5, atol=1e-5 * np.abs(expect).max())
    assert not got[weight == 0].any()
    assert channel_response == 2 or np.abs(got - got.sum(-1, keepdims=True) / 3).max() > 1e-3  # channels differ


def test_relative_weights_and_median_reference(device, rng):
    """With `relative` the response is the L2 one times min(1, exp(s_ref[v] - s)); the reference
    comes from the per-view histogram's median (warptex/estimator.reference_from_histogram)."""
    from warptex.estimator import reference_from_histogram
    from warptex.reference import robust as RR

    image, image_plus, image_minus, target, weight, s = _inputs(rng)
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    ref = np.linspace(-2.0, 0.5, V).astype(np.float32)
    zeros = lambda: arr(np.zeros(P, np.float32), float)  # noqa: E731
    response = zeros()
    wp.launch(K.pixel_loss_update, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(image_plus, wp.vec4), arr(image_minus, wp.vec4), arr(target, wp.vec3),
                      arr(weight, float), arr(s, float), zeros(), zeros(), wp.vec3(1.0, 1.0, 1.0), 0, 1, 1e-6, 1e-3, 0,
                      0, 0.0, 0.9, 0.999, 1e-8, 1.0, 1.0, 0, arr(ref, float), H * W, 1, 0, *_no_censor(device)],
              outputs=[zeros(), response, wp.zeros(1, dtype=wp.vec3, device=device)])
    _, plain, _ = R.pixel_loss(image, image_plus, image_minus, target, weight, s, (1, 1, 1), 0, 0, 1e-6, 1e-3, 0)
    scale = np.minimum(1.0, np.exp(np.repeat(ref, H * W) - s))
    np.testing.assert_allclose(response.numpy(), plain * scale, rtol=1e-4, atol=1e-6 * np.abs(plain).max())

    copies = 3  # pixels take turns in 3 histograms per view
    hist = wp.zeros(V * copies * K.HISTOGRAM_BINS, dtype=wp.int32, device=device)
    wp.launch(K.view_error_histogram, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(target, wp.vec3), arr(weight, float), wp.vec3(1.0, 1.0, 1.0), 0, H * W,
                      arr(s, float), 0, copies], outputs=[hist])
    n = RR.weighted_sq_norm(image[:, :3].astype(np.float64) - target, (1, 1, 1), 0).reshape(V, -1)
    on = (weight > 0).reshape(V, -1)
    counts = hist.numpy().reshape(V, copies, -1)
    assert np.all(counts.sum((1, 2)) == on.sum(1)) and np.all(counts.sum(2) > 0)
    got = reference_from_histogram(counts.sum(1), 20.0)
    for v in range(V):
        expected = np.log(20.0 * np.median(n[v][on[v]]))
        assert abs(got[v] - expected) < 0.5 * np.log(2.0) + 1e-6, (got[v], expected)
    got = reference_from_histogram(counts.sum(1), 1.0, 0.25)  # another quantile (inlier_quantile)
    for v in range(V):
        expected = np.log(np.quantile(n[v][on[v]], 0.25))
        assert abs(got[v] - expected) < 0.5 * np.log(2.0) + 1e-6, (got[v], expected)
    # Held at a ceiling (inlier_ceiling): the level is min(median, ceiling), before the factor.
    ceiling = float(np.exp(np.median([np.log(np.median(n[v][on[v]])) for v in range(V)])))
    got = reference_from_histogram(counts.sum(1), 20.0, 0.5, ceiling)
    for v in range(V):
        expected = np.log(20.0 * min(np.median(n[v][on[v]]), ceiling))
        assert abs(got[v] - expected) < 0.5 * np.log(2.0) + 1e-6, (got[v], expected)
    assert np.all(got <= np.log(20.0 * ceiling) + 1e-5)
    # Of the sigmas instead: the median of sigma^2 = exp(s).
    hist.zero_()
    wp.launch(K.view_error_histogram, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(target, wp.vec3), arr(weight, float), wp.vec3(1.0, 1.0, 1.0), 0, H * W,
                      arr(s, float), 1, copies], outputs=[hist])
    got = reference_from_histogram(hist.numpy().reshape(V, copies, -1).sum(1), 20.0)
    for v in range(V):
        expected = np.log(20.0) + np.median(s.reshape(V, -1)[v][on[v]])
        assert abs(got[v] - expected) < 0.5 * np.log(2.0) + 1e-6, (got[v], expected)


def test_pixel_log_variance_start(device, rng):
    """s_p = log(||Phi e_p||_w^2 + the view's floor): the uncertainty's per-pixel start."""
    from warptex.reference import robust as RR

    image, _, _, target, _, _ = _inputs(rng)
    floor = rng.uniform(1e-4, 1e-2, V).astype(np.float32)
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    s = wp.zeros(P, dtype=float, device=device)
    wp.launch(K.pixel_log_variance, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(target, wp.vec3), wp.vec3(0.1, 1.0, 1.0), 1, arr(floor, float), H * W],
              outputs=[s])
    n = RR.weighted_sq_norm(image[:, :3].astype(np.float64) - target, (0.1, 1.0, 1.0), 1)
    np.testing.assert_allclose(s.numpy(), np.log(n + np.repeat(floor, H * W)), rtol=1e-5, atol=1e-5)


def test_channel_leak(device, rng):
    """The optimizer's channel probe: the largest own and cross-channel responses over weighted pixels."""
    from warptex.kernels.elementwise import channel_leak

    image = rng.uniform(0, 1, (P, 4)).astype(np.float32)
    plus = image.copy()
    plus[:, 0] += rng.uniform(0, 0.05, P)
    plus[:, 2] += rng.uniform(0, 1e-4, P)
    weight = (rng.random(P) < 0.7).astype(np.float32)
    plus[weight == 0, 1] += 1.0  # unweighted pixels do not count
    out = wp.zeros(2, dtype=float, device=device)
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    wp.launch(channel_leak, dim=P, device=device, inputs=[arr(image, wp.vec4), arr(plus, wp.vec4), arr(weight, float)],
              outputs=[out])
    d = np.abs(plus - image)[weight > 0]
    np.testing.assert_allclose(out.numpy(), [d[:, 0].max(), d[:, 1:3].max()], rtol=1e-5)


def _no_censor(device):
    """pixel_loss_update's censoring inputs, off."""
    return [wp.zeros(1, dtype=wp.uint8, device=device), wp.zeros(12, dtype=float, device=device), 0, 0]


@pytest.mark.parametrize("use_colour", [0, 1])
def test_censored_error_matches_reference(use_colour, device, rng):
    """With censoring the response is the reference's against the one-sided error
    (warptex/reference/colour.censored_error), and moves where a clipped channel is crossed."""
    from warptex.reference import colour as RC

    image, image_plus, image_minus, target, weight, s = _inputs(rng)
    bits = rng.integers(0, 64, P).astype(np.uint8)
    bits[rng.random(P) < 0.3] = 0
    bits = np.where((bits & 7) & (bits >> 3), bits & 7, bits).astype(np.uint8)  # low and high never together
    maps = np.repeat(np.eye(3, 4)[None], V, 0) + rng.normal(0, 0.3, (V, 3, 4))
    arr = lambda a, dt: wp.array(a, dtype=dt, device=device)  # noqa: E731
    zeros = lambda: arr(np.zeros(P, np.float32), float)  # noqa: E731
    response = zeros()
    wp.launch(K.pixel_loss_update, dim=P, device=device,
              inputs=[arr(image, wp.vec4), arr(image_plus, wp.vec4), arr(image_minus, wp.vec4), arr(target, wp.vec3),
                      arr(weight, float), arr(s, float), zeros(), zeros(), wp.vec3(1.0, 1.0, 1.0), 0, 0, 1e-6, 1e-3, 0,
                      0, 0.0, 0.9, 0.999, 1e-8, 1.0, 1.0, 0, zeros(), H * W, 0, 0,
                      arr(bits, wp.uint8), arr(maps.astype(np.float32).reshape(-1), float), use_colour, 1],
              outputs=[zeros(), response, wp.zeros(1, dtype=wp.vec3, device=device)])
    e = RC.censored_error(image[:, :3].astype(np.float64) - target, bits, maps.astype(np.float32), V, use_colour)
    di = (image_plus[:, :3].astype(np.float64) - image[:, :3]) / 1e-3
    expect = weight * (2.0 * e * di).sum(1)  # the plain L2 gradient 2 e . dI
    np.testing.assert_allclose(response.numpy(), expect, rtol=1e-4, atol=1e-4 * np.abs(expect).max())
    _, uncensored, _ = R.pixel_loss(image, image_plus, image_minus, target, weight, s, (1, 1, 1), 0, 0, 1e-6, 1e-3, 0)
    moved = np.abs(uncensored - expect) > 1e-3 * np.abs(expect).max()
    assert moved[bits > 0].mean() > 0.2 and not moved[bits == 0].any()


def test_censoring_keeps_the_error_beyond_the_bound():
    """A channel clipped at 0 keeps the error of a render above 0 and drops that of one below;
    clipped at 1 the reverse (identity map)."""
    from warptex.reference import colour as RC

    e = np.array([[0.2, -0.2, 0.1], [-0.3, 0.1, 0.4]])
    out = RC.censored_error(e, np.array([1 | 2, 8 | 16]), np.eye(3, 4)[None], 1, 0)
    np.testing.assert_allclose(out, [[0.2, 0.0, 0.1], [-0.3, 0.0, 0.4]])
