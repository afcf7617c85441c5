"""kernels/scatter.py against warptex/reference/gradient.py (CPU), and the end-to-end check that
the stochastic texture gradient (perturb -> render -> pixel_loss -> scatter) matches the dense
finite-difference gradient through the engine's own sampler."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels import loss as L
from warptex.kernels import perturb as P
from warptex.kernels import footprint as F
from warptex.kernels import scatter as S
from warptex.kernels.sampling import TextureSet, sample_trilinear
from warptex.kernels.sampling import mip_lambda as engine_mip_lambda
from warptex.reference import gradient as R
from warptex.reference import robust as RR
from warptex.texture_set import TextureSetBuffer
from warptex.textures import make_layout

SEED, MAP_ID = 7, 2


def _v(a, dtype, device):
    a = np.ascontiguousarray(a, np.int32 if dtype is wp.int32 else np.float32)
    return wp.array(a, dtype=dtype, device=device)


def random_pixels(rng, n, shapes, minified_fraction=0.5, max_lambda=3.5):
    """Pixels on random materials (some -1), uvs across the wrap seam, magnified and minified."""
    m_count = len(shapes)
    material = rng.integers(-1, m_count, n).astype(np.int32)
    uv = rng.uniform(-1.2, 2.2, (n, 2)).astype(np.float32)
    # Some exactly on the seam and texel-centre-ish values, where the wrap has to kick in.
    uv[: n // 8] = rng.choice([0.0, 1.0, -1e-7, 0.999999], (n // 8, 2))
    lam = np.where(rng.random(n) < minified_fraction, rng.uniform(0.0, max_lambda, n), rng.uniform(-4, 0, n))
    size = np.array([max(s) if s else 1 for s in shapes])[np.maximum(material, 0)]
    angle = rng.uniform(0, 2 * np.pi, n)
    r = 2.0**lam / size
    uv_dx = np.stack([r * np.cos(angle), r * np.sin(angle)], 1).astype(np.float32)
    uv_dy = (np.stack([-np.sin(angle), np.cos(angle)], 1) * (r * rng.uniform(0.3, 1.0, n))[:, None]).astype(np.float32)
    weight = rng.uniform(0.2, 1.0, n).astype(np.float32)
    weight[rng.random(n) < 0.1] = 0.0
    response = rng.normal(0, 1, n).astype(np.float32)
    return response, material, uv, uv_dx, uv_dy, weight


class Scatter:
    """Launches scatter_response + perturbation_mip_level + gather_gradient as the optimizer will."""

    def __init__(self, layout, device):
        self.buf = TextureSetBuffer(layout, device)
        self.layout, self.device = layout, device
        mip = self.buf.mip
        n = mip.size // layout.channels
        self.accumulator = wp.zeros(2 * n, dtype=float, device=device)
        self.pyr_response = self.accumulator[:n]
        self.pyr_parent = self.accumulator[n:]
        self.pyr_weight = wp.zeros(n, dtype=float, device=device)
        self.zbar = wp.zeros(mip.size, dtype=float, device=device)
        self.grad = wp.zeros(layout.size, dtype=float, device=device)
        self.grad_weight = wp.zeros(layout.size // layout.channels, dtype=float, device=device)
        self.tables = [self.buf.level_offset, self.buf.level_width, self.buf.level_height, self.buf.levels]
        self.rows = self.buf.levels.shape[0]

    def lod(self, material, uv_dx, uv_dy):
        out = wp.zeros(material.shape[0], dtype=float, device=self.device)
        wp.launch(F.footprint_lod, dim=material.shape[0], device=self.device,
                  inputs=[material, uv_dx, uv_dy, *self.tables[1:]], outputs=[out])
        return out

    def __call__(self, response, material, uv, uv_dx, uv_dy, weight, step, footprint_weighted=0,
                 min_weight=0.0, accumulate_weight=1, parents=False, accumulated=False, lod=None):
        """lod: the per-pixel level of detail (default: footprint_lod from uv_dx, uv_dy, what
        the Warp sampler uses); parents: the footprint-list scatter (kernels/footprint.py; no weight accumulation);
        accumulated: the top-down gather (accumulate_down + gather_gradient_accumulated), with the
        W_t of the previous call."""
        dev, C = self.device, self.layout.channels
        lod = lod if lod is not None else self.lod(material, uv_dx, uv_dy)
        self.accumulator.zero_()
        if accumulate_weight:
            self.pyr_weight.zero_()
        if parents:
            P = len(material)
            listed = wp.zeros(P, dtype=wp.int32, device=dev)
            position = wp.zeros(P, dtype=wp.int32, device=dev)
            wp.launch(F.footprint_count, dim=P, device=dev, inputs=[material, self.tables[3]], outputs=[listed])
            wp.utils.array_scan(listed, position, inclusive=False)
            n = int(listed.numpy().sum())
            pixel = wp.zeros(n, dtype=wp.int32, device=dev)
            targets = wp.zeros(n, dtype=wp.vec4i, device=dev)
            wp.launch(F.footprint_fill, dim=P, device=dev,
                      inputs=[material, uv, lod, *self.tables, C, self.pyr_response.shape[0], listed, position],
                      outputs=[pixel, targets])
            np.testing.assert_array_equal(pixel.numpy(), np.flatnonzero(listed.numpy()))
            self.general = int((targets.numpy()[:, 0] == -2).sum())
            # Pixels of weight 0 carry d = 0 (the loss kernel's rule), which the list skips.
            masked = wp.array(np.where(weight.numpy() > 0, response.numpy(), 0.0).astype(np.float32), device=dev)
            wp.launch(F.scatter_footprints, dim=n, device=dev,
                      inputs=[masked, pixel, targets, material, uv, lod, *self.tables, C],
                      outputs=[self.accumulator])
        else:
            wp.launch(S.scatter_response, dim=len(material), device=dev,
                      inputs=[response, material, uv, lod, weight, *self.tables, C, footprint_weighted,
                              accumulate_weight],
                      outputs=[self.pyr_response, self.pyr_weight])
        for lv in range(1, self.buf.max_levels):
            wp.launch(S.perturbation_mip_level, dim=(self.rows, self.buf._level_texels[lv]), device=dev,
                      inputs=[SEED, step, MAP_ID, lv, *self.tables, C], outputs=[self.zbar])
        if accumulated:
            for lv in range(self.buf.max_levels - 1, 0, -1):
                wp.launch(S.accumulate_down, dim=(self.rows, self.buf._level_texels[lv]), device=dev,
                          inputs=[self.pyr_response, self.pyr_parent, lv, *self.tables, C], outputs=[self.zbar])
            wp.launch(S.gather_gradient_accumulated, dim=(self.rows, self.buf._level_texels[0]), device=dev,
                      inputs=[self.pyr_response, self.pyr_parent, self.zbar, self.grad_weight, SEED, step, MAP_ID,
                              *self.tables, C, min_weight], outputs=[self.grad])
            return self.grad.numpy(), self.grad_weight.numpy()
        wp.launch(S.gather_gradient, dim=(self.rows, self.buf._level_texels[0]), device=dev,
                  inputs=[self.pyr_response, self.pyr_parent, self.pyr_weight, self.zbar, SEED, step, MAP_ID, *self.tables, C,
                          footprint_weighted, min_weight],
                  outputs=[self.grad, self.grad_weight])
        return self.grad.numpy(), self.grad_weight.numpy()


SHAPES = [(8, 8), (5, 6), None, (4, 8)]  # (height, width): square, odd both ways, absent, non-square


@pytest.mark.parametrize("name", ["base_color", "roughness"])
@pytest.mark.parametrize("footprint_weighted", [0, 1])
def test_scatter_matches_reference(name, footprint_weighted, device, rng):
    layout = make_layout(name, SHAPES)
    pix = random_pixels(rng, 300, SHAPES)
    scatter = Scatter(layout, device)
    arrs = [_v(pix[0], float, device), _v(pix[1], wp.int32, device), _v(pix[2], wp.vec2, device),
            _v(pix[3], wp.vec2, device), _v(pix[4], wp.vec2, device), _v(pix[5], float, device)]
    grad, gw = scatter(*arrs, step=3, footprint_weighted=footprint_weighted, min_weight=0.05)
    rgrad, rgw = R.scatter_gradient(*pix, layout, SEED, 3, MAP_ID, footprint_weighted, min_weight=0.05)
    np.testing.assert_allclose(gw, rgw, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(grad, rgrad, rtol=1e-5, atol=1e-5 * np.abs(rgrad).max())
    # The summed weight is the transpose of the engine's sampling applied to the pixel weights.
    for m, shape in enumerate(SHAPES):
        if shape is None:
            continue
        s = R.sampling_matrix(pix[2], pix[3], pix[4], pix[1], shape[1], shape[0], m)
        o = layout.offsets[m] // layout.channels
        np.testing.assert_allclose(gw[o : o + s.shape[1]], pix[5] @ s, rtol=1e-5, atol=1e-6)
    # Texels of the material that has no map are never written, the rest is finite.
    assert np.isfinite(grad).all()
    # Later steps reuse the static weights without re-accumulating them.
    grad2, gw2 = scatter(*arrs, step=4, footprint_weighted=footprint_weighted, min_weight=0.05,
                         accumulate_weight=0)
    rgrad2, _ = R.scatter_gradient(*pix, layout, SEED, 4, MAP_ID, footprint_weighted, min_weight=0.05)
    np.testing.assert_allclose(gw2, rgw, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(grad2, rgrad2, rtol=1e-5, atol=1e-5 * np.abs(rgrad2).max())


@pytest.mark.parametrize("name", ["base_color", "roughness"])
def test_parent_tap_scatter_matches_reference(name, device, rng):
    """The fast scatter (footprint lists, parent taps at level l + 1) gives the general scatter's
    gradient, also with the top-down gather: on
    power-of-two maps (the fast path), odd and non-square ones (the fallback), uvs on the seam
    and at texel centres (weights of exactly 0)."""
    shapes = [(16, 16), (5, 6), (4, 8), None, (8, 2)]
    layout = make_layout(name, shapes)
    pix = list(random_pixels(rng, 600, shapes, minified_fraction=0.7, max_lambda=4.0))
    # Texel-centre uvs on the 16 x 16 map: bilinear weights of exactly 0 at some level.
    pix[2][:40] = ((rng.integers(0, 16, (40, 2)) + 0.5) / 16).astype(np.float32)
    pix[1][:40] = 0
    scatter = Scatter(layout, device)
    arrs = [_v(pix[0], float, device), _v(pix[1], wp.int32, device), _v(pix[2], wp.vec2, device),
            _v(pix[3], wp.vec2, device), _v(pix[4], wp.vec2, device), _v(pix[5], float, device)]
    scatter(*arrs, step=3, min_weight=0.05)  # the static weights, as the optimizer's first step
    assert scatter.pyr_parent.numpy().max() == 0.0
    for step, accumulated in ((3, False), (4, False), (5, True), (6, True)):
        grad, gw = scatter(*arrs, step=step, min_weight=0.05, accumulate_weight=0, parents=True,
                           accumulated=accumulated)
        rgrad, rgw = R.scatter_gradient(*pix, layout, SEED, step, MAP_ID, 0, min_weight=0.05)
        np.testing.assert_allclose(gw, rgw, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(grad, rgrad, rtol=1e-5, atol=1e-5 * np.abs(rgrad).max())
    # The fast path did carry most minified pixels, and the general one some (the test would
    # pass vacuously otherwise).
    assert (scatter.pyr_parent.numpy() != 0).sum() > 40
    assert 0 < scatter.general < 200


def test_scatter_uses_the_reported_lod(device, rng):
    """An engine whose sampler picks other levels (here: a +1 bias and per-pixel jitter, as a
    driver's own LOD formula would) is transposed through the lod it reports, on the general
    and the fast path alike, not through the uv footprint."""
    shapes = [(16, 16), (5, 6), (8, 4)]
    layout = make_layout("base_color", shapes)
    pix = list(random_pixels(rng, 500, shapes, minified_fraction=0.6, max_lambda=3.0))
    scatter = Scatter(layout, device)
    arrs = [_v(pix[0], float, device), _v(pix[1], wp.int32, device), _v(pix[2], wp.vec2, device),
            _v(pix[3], wp.vec2, device), _v(pix[4], wp.vec2, device), _v(pix[5], float, device)]
    derived = scatter.lod(arrs[1], arrs[3], arrs[4]).numpy()
    reported = (derived + 1.0 + rng.uniform(-0.3, 0.3, derived.shape)).astype(np.float32)
    lod = _v(reported, float, device)
    grad, gw = (a.copy() for a in scatter(*arrs, step=3, min_weight=0.05, lod=lod))  # (CPU: views)
    rgrad, rgw = R.scatter_gradient(*pix, layout, SEED, 3, MAP_ID, 0, min_weight=0.05, lod=reported)
    np.testing.assert_allclose(gw, rgw, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(grad, rgrad, rtol=1e-5, atol=1e-5 * np.abs(rgrad).max())
    fast, _ = scatter(*arrs, step=4, min_weight=0.05, accumulate_weight=0, parents=True, accumulated=True, lod=lod)
    rfast, _ = R.scatter_gradient(*pix, layout, SEED, 4, MAP_ID, 0, min_weight=0.05, lod=reported)
    np.testing.assert_allclose(fast, rfast, rtol=1e-5, atol=1e-5 * np.abs(rfast).max())
    # The footprint-derived levels give another support: the reported lod is really used.
    _, gw_derived = scatter(*arrs, step=3, min_weight=0.05)
    assert np.abs(gw_derived - gw).max() > 0.1 * np.abs(gw).max()


def test_never_hit_texels_get_their_share(device, rng):
    """A few heavily minified pixels reach every texel through the coarse levels."""
    layout = make_layout("base_color", [(8, 8)])
    n = 6
    uv = rng.random((n, 2)).astype(np.float32)
    uv_dx = np.tile(np.float32([[2.6 / 8, 0.0]]), (n, 1))  # lambda = log2(2.6 * ...) ~ 1.38 .. 3
    uv_dx[:3] *= 3.0
    uv_dy = uv_dx[:, ::-1].copy()
    response = np.ones(n, np.float32)
    weight = np.ones(n, np.float32)
    material = np.zeros(n, np.int32)
    arrs = [_v(response, float, device), _v(material, wp.int32, device), _v(uv, wp.vec2, device),
            _v(uv_dx, wp.vec2, device), _v(uv_dy, wp.vec2, device), _v(weight, float, device)]
    scatter = Scatter(layout, device)
    reached = np.zeros(layout.size, bool)
    for step in range(4):  # a coarse Zbar can be exactly 0 in one draw (signs cancel), not in all
        grad, gw = scatter(*arrs, step=step)
        assert (gw > 0).all()
        reached |= grad != 0
        rgrad, _ = R.scatter_gradient(response, material, uv, uv_dx, uv_dy, weight, layout, SEED, step, MAP_ID)
        np.testing.assert_allclose(grad, rgrad, rtol=1e-5, atol=1e-6)
    assert reached.all()
    # The same pixels magnified would leave most texels untouched.
    arrs[3] = _v(uv_dx / 16, wp.vec2, device)
    arrs[4] = _v(uv_dy / 16, wp.vec2, device)
    _, gw = scatter(*arrs, step=0)
    assert (gw > 0).sum() <= 4 * n


@wp.kernel(enable_backward=False)
def _lambda_kernel(ts: TextureSet, material: wp.array(dtype=wp.int32), uv_dx: wp.array(dtype=wp.vec2),
                   uv_dy: wp.array(dtype=wp.vec2), out: wp.array(dtype=float), out_engine: wp.array(dtype=float)):
    i = wp.tid()
    m = material[i]
    out[i] = S.mip_lambda(uv_dx[i], uv_dy[i], ts.level_width[m, 0], ts.level_height[m, 0], ts.levels[m])
    out_engine[i] = engine_mip_lambda(ts, m, uv_dx[i], uv_dy[i])


def test_mip_lambda_is_the_engines(device, rng):
    layout = make_layout("roughness", SHAPES)
    _, material, _, uv_dx, uv_dy, _ = random_pixels(rng, 200, SHAPES)
    material = np.where(material == 2, 0, np.maximum(material, 0)).astype(np.int32)
    buf = TextureSetBuffer(layout, device)
    out = [wp.zeros(200, dtype=float, device=device) for _ in range(2)]
    wp.launch(_lambda_kernel, dim=200, device=device,
              inputs=[buf.struct, _v(material, wp.int32, device), _v(uv_dx, wp.vec2, device),
                      _v(uv_dy, wp.vec2, device)], outputs=out)
    np.testing.assert_array_equal(out[0].numpy(), out[1].numpy())
    ref = [R.mip_lambda(a, b, SHAPES[m][1], SHAPES[m][0], buf.mip.levels[m]) for a, b, m in zip(uv_dx, uv_dy, material)]
    np.testing.assert_allclose(out[0].numpy(), ref, rtol=1e-5, atol=1e-5)


@wp.kernel(enable_backward=False)
def _render_kernel(ts: TextureSet, material: wp.array(dtype=wp.int32), uv: wp.array(dtype=wp.vec2),
                   uv_dx: wp.array(dtype=wp.vec2), uv_dy: wp.array(dtype=wp.vec2), gamma: float,
                   out: wp.array(dtype=wp.vec4)):
    """The test's black-box engine: the real trilinear sampler, then a fixed gamma curve."""
    i = wp.tid()
    c = sample_trilinear(ts, material[i], uv[i], uv_dx[i], uv_dy[i])
    out[i] = wp.vec4(wp.pow(c[0], gamma), wp.pow(c[1], gamma), wp.pow(c[2], gamma), 1.0)


def test_reference_sampling_matches_engine(device, rng):
    """The reference's sampling weights (used by the reference scatter) are the engine's."""
    layout = make_layout("base_color", SHAPES)
    pix = random_pixels(rng, 200, SHAPES)
    flat = rng.random(layout.size).astype(np.float32)
    buf = TextureSetBuffer(layout, device)
    buf.upload(flat)
    out = wp.zeros(200, dtype=wp.vec4, device=device)
    wp.launch(_render_kernel, dim=200, device=device,
              inputs=[buf.struct, _v(pix[1], wp.int32, device), _v(pix[2], wp.vec2, device),
                      _v(pix[3], wp.vec2, device), _v(pix[4], wp.vec2, device), 1.0], outputs=[out])
    got = out.numpy()[:, :3]
    expect = np.ones((200, 3))
    for m, shape in enumerate(SHAPES):
        if shape is None:
            continue
        s = R.sampling_matrix(pix[2], pix[3], pix[4], pix[1], shape[1], shape[0], m)
        o, n = layout.offsets[m], shape[0] * shape[1]
        sel = pix[1] == m
        expect[sel] = (s @ flat[o : o + 3 * n].reshape(n, 3))[sel]
    np.testing.assert_allclose(got, expect, rtol=1e-5, atol=1e-6)


def _gamma_problem(device, rng):
    """400 pixels on one 8 x 8 map, magnified and minified, seen through the test's black-box
    engine (trilinear sampler, then a gamma curve per channel): (layout, n, geo, weight, texels,
    target, render)."""
    layout = make_layout("base_color", [(8, 8)])
    n = 400
    _, material, uv, uv_dx, uv_dy, weight = random_pixels(rng, n, [(8, 8)], 0.4, 3.0)
    material[:] = 0
    texels = rng.uniform(0.2, 0.8, layout.size).astype(np.float32)
    target = rng.uniform(0.0, 1.0, (n, 3)).astype(np.float32)
    geo = [_v(material, wp.int32, device), _v(uv, wp.vec2, device), _v(uv_dx, wp.vec2, device),
           _v(uv_dy, wp.vec2, device)]
    buf = TextureSetBuffer(layout, device)

    def render(flat):
        buf.upload(flat)
        out = wp.zeros(n, dtype=wp.vec4, device=device)
        wp.launch(_render_kernel, dim=n, device=device, inputs=[buf.struct, *geo, 1.0 / 2.2], outputs=[out])
        return out

    return layout, n, geo, weight, texels, target, render


def _dense_gradient(total_loss, texels, h=1e-2):
    """Central differences of total_loss, one texel channel at a time."""
    dense = np.zeros(texels.size)
    for i in range(texels.size):
        e = np.zeros(texels.size)
        e[i] = h
        dense[i] = (total_loss(texels + e) - total_loss(texels - e)) / (2 * h)
    return dense


def _estimator_vs_dense(device, rng, central, footprint_weighted, steps):
    """Mean over `steps` Z draws of the normalized estimate, and the dense gradient / W."""
    layout, n, geo, weight, texels, target, render = _gamma_problem(device, rng)
    eps, colour_w, eps_stab = 1e-3, (0.1, 1.0, 1.0), 1e-4
    s = rng.normal(-2.0, 0.5, n).astype(np.float32)
    w_arr, tgt_arr, s_arr = _v(weight, float, device), _v(target, wp.vec3, device), _v(s, float, device)

    def total_loss(flat):
        img = render(flat.astype(np.float32)).numpy().astype(np.float64)
        e = img[:, :3] - target
        return float((weight * RR.robust_loss(e, s.astype(np.float64), colour_w, 1, 1, eps_stab)).sum())

    base = wp.array(texels, dtype=float, device=device)
    image = render(base)
    out = [wp.zeros(n, dtype=float, device=device) for _ in range(3)]
    scatter = Scatter(layout, device)
    plus = wp.zeros_like(base)
    minus = wp.zeros_like(base)
    acc = np.zeros(layout.size)
    for step in range(steps):
        wp.launch(P.perturb, dim=layout.size, device=device, inputs=[base, SEED, step, MAP_ID, eps, 1.0],
                  outputs=[plus])
        image_plus = render(plus)
        image_minus = image_plus
        if central:
            wp.launch(P.perturb, dim=layout.size, device=device, inputs=[base, SEED, step, MAP_ID, eps, -1.0],
                      outputs=[minus])
            image_minus = render(minus)
        wp.launch(L.pixel_loss, dim=n, device=device,
                  inputs=[image, image_plus, image_minus, tgt_arr, w_arr, s_arr, wp.vec3(*colour_w), 1, 1,
                          eps_stab, eps, int(central)], outputs=out)
        grad, gw = scatter(out[1], *geo, w_arr, step, footprint_weighted, accumulate_weight=int(step == 0))
        acc += grad
    dense = _dense_gradient(total_loss, texels)
    w_texel = np.repeat(gw, layout.channels)
    expected = np.where(w_texel > 0, dense / np.maximum(w_texel, 1e-30), 0.0)
    return acc / steps, expected


def _cosine(a, b):
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


@pytest.mark.parametrize("central", [False, True])
def test_estimator_matches_dense_gradient(central, device, rng):
    """THE key property: averaged over Z draws, the estimate is the dense gradient divided per
    texel by the same summed footprint weight W_t that normalizes it (not the raw sum)."""
    est, expected = _estimator_vs_dense(device, rng, central, 0, steps=400)
    cos = _cosine(est, expected)
    print(f"central={central} unbiased estimator: cosine {cos:.4f}")
    assert cos > 0.95


def test_footprint_weighted_estimator_is_close(device, rng):
    """The lower-variance weighted splat is biased but still points the same way."""
    est, expected = _estimator_vs_dense(device, rng, False, 1, steps=400)
    cos = _cosine(est, expected)
    print(f"footprint-weighted estimator: cosine {cos:.4f}")
    assert cos > 0.8


# -- the sampled estimator (kernels/sampled.py) ---------------------------------------------------

from warptex.kernels import sampled as SP  # noqa: E402


def _sampled(layout, device, response3, material, uv, lod, weight_sum, step, min_weight, absolute=0):
    """scatter_sampled + gather_sampled as the optimizer launches them."""
    buf = TextureSetBuffer(layout, device)
    tables = [buf.level_offset, buf.level_width, buf.level_height, buf.levels]
    acc = wp.zeros(buf.mip.size // layout.channels, dtype=wp.vec4, device=device)
    grad = wp.zeros(layout.size, dtype=float, device=device)
    wp.launch(SP.scatter_sampled, dim=material.shape[0], device=device,
              inputs=[response3, material, uv, lod, *tables, layout.channels, absolute], outputs=[acc])
    wp.launch(SP.gather_sampled, dim=(buf.levels.shape[0], buf._level_texels[0]), device=device,
              inputs=[acc, weight_sum, SEED, step, MAP_ID, *tables, layout.channels, min_weight], outputs=[grad])
    return grad.numpy()


@pytest.mark.parametrize("name", ["base_color", "roughness"])
def test_sampled_scatter_matches_reference(name, device, rng):
    """S^T r per channel, times zeta_c, over W_t: on square, odd, non-square and absent maps, uvs
    across the seam, magnified and minified pixels, and a reported lod that is not the
    footprint's (a biased, jittered driver LOD)."""
    layout = make_layout(name, SHAPES)
    pix = list(random_pixels(rng, 300, SHAPES, minified_fraction=0.6, max_lambda=3.5))
    response3 = rng.normal(0, 1, (300, 3)).astype(np.float32)
    response3[pix[5] == 0] = 0.0  # the loss kernel's rule
    scatter = Scatter(layout, device)
    arrs = [_v(pix[0], float, device), _v(pix[1], wp.int32, device), _v(pix[2], wp.vec2, device),
            _v(pix[3], wp.vec2, device), _v(pix[4], wp.vec2, device), _v(pix[5], float, device)]
    derived = scatter.lod(arrs[1], arrs[3], arrs[4]).numpy()
    for step, reported in ((3, derived), (4, (derived + 0.7 + rng.uniform(-0.3, 0.3, 300)).astype(np.float32))):
        lod = _v(reported, float, device)
        _, gw = (a.copy() for a in scatter(*arrs, step=step, min_weight=0.05, lod=lod))
        grad = _sampled(layout, device, _v(response3, wp.vec3, device), arrs[1], arrs[2], lod,
                        _v(gw, float, device), step, 0.05)
        expect = R.sampled_gradient(response3, pix[1], pix[2], pix[3], pix[4], pix[5], layout, SEED, step, MAP_ID,
                                    min_weight=0.05, lod=reported)
        np.testing.assert_allclose(grad, expect, rtol=1e-5, atol=1e-5 * np.abs(expect).max())
        assert np.abs(expect).max() > 0.1
        # The spread of the same evidence (absolute): the scatter of |r_p|, and the agreement
        # |grad| / spread is at most 1, below 1 where a texel's pixels pull both ways.
        spread = _sampled(layout, device, _v(response3, wp.vec3, device), arrs[1], arrs[2], lod,
                          _v(gw, float, device), step, 0.05, absolute=1)
        expect_spread = R.sampled_gradient(np.abs(response3), pix[1], pix[2], pix[3], pix[4], pix[5], layout, SEED,
                                           step, MAP_ID, min_weight=0.05, lod=reported)
        np.testing.assert_allclose(spread, expect_spread, rtol=1e-5, atol=1e-5 * np.abs(expect_spread).max())
        seen = np.abs(spread) > 1e-6
        ratio = np.abs(grad[seen]) / np.abs(spread[seen])
        assert ratio.max() <= 1.0 + 1e-5 and ratio.min() < 0.5


def test_perturb_channels_matches_reference(device, rng):
    texels = rng.random(3 * 40).astype(np.float32)
    out = wp.zeros(120, dtype=float, device=device)
    for sign in (1.0, -1.0):
        wp.launch(P.perturb_channels, dim=120, device=device,
                  inputs=[_v(texels, float, device), SEED, 5, MAP_ID, 1e-3, sign, 3], outputs=[out])
        np.testing.assert_array_equal(out.numpy(), R.perturb_channels(texels, SEED, 5, MAP_ID, 1e-3, sign, 3))
    shift = (out.numpy() - texels).reshape(40, 3)
    assert np.allclose(shift, shift[:1], atol=1e-7)  # one sign per channel, shared by every texel


def _sampled_vs_dense(device, rng, channel_response, steps, central):
    """Mean over `steps` draws of the sampled estimate through a black-box engine (trilinear
    sampler, then a gamma curve per channel), and the dense gradient / W_t."""
    layout, n, geo, weight, texels, target, render = _gamma_problem(device, rng)
    eps, colour_w = 1e-3, (0.1, 1.0, 1.0)
    w_arr, tgt_arr = _v(weight, float, device), _v(target, wp.vec3, device)

    def total_loss(flat):
        img = render(flat.astype(np.float32)).numpy().astype(np.float64)
        return float((weight * RR.weighted_sq_norm(img[:, :3] - target, colour_w, 1)).sum())

    base = wp.array(texels, dtype=float, device=device)
    image = render(base)
    scatter = Scatter(layout, device)
    lod = scatter.lod(geo[0], geo[2], geo[3])
    _, gw = (a.copy() for a in scatter(_v(np.zeros(n), float, device), *geo, w_arr, 0, lod=lod))
    plus, minus = wp.zeros_like(base), wp.zeros_like(base)
    response3 = wp.zeros(n, dtype=wp.vec3, device=device)
    zeros = wp.zeros(n, dtype=float, device=device)
    acc = np.zeros(layout.size)
    for step in range(steps):
        wp.launch(P.perturb_channels, dim=layout.size, device=device, inputs=[base, SEED, step, MAP_ID, eps, 1.0, 3],
                  outputs=[plus])
        image_plus = render(plus)
        image_minus = image_plus
        if central:
            wp.launch(P.perturb_channels, dim=layout.size, device=device,
                      inputs=[base, SEED, step, MAP_ID, eps, -1.0, 3], outputs=[minus])
            image_minus = render(minus)
        wp.launch(L.pixel_loss_update, dim=n, device=device,
                  inputs=[image, image_plus, image_minus, tgt_arr, w_arr, zeros, zeros, zeros, wp.vec3(*colour_w), 1,
                          0, 1e-6, eps, int(central), 0, 0.0, 0.9, 0.999, 1e-8, 1.0, 1.0, 0, zeros, n, 0,
                          channel_response, wp.zeros(1, dtype=wp.uint8, device=device),
                          wp.zeros(12, dtype=float, device=device), 0, 0], outputs=[zeros, zeros, response3])
        acc += _sampled(layout, device, response3, geo[0], geo[1], lod, _v(gw, float, device), step, 0.0)
    dense = _dense_gradient(total_loss, texels)
    w_texel = np.repeat(gw, layout.channels)
    return acc / steps, np.where(w_texel > 0, dense / np.maximum(w_texel, 1e-30), 0.0)


@pytest.mark.parametrize("central", [False, True])
def test_sampled_estimator_is_the_gradient_in_one_draw(central, device, rng):
    """THE property of the sampled estimator: through an engine that shades each pixel from its
    own sampled texture value, channel by channel, ONE draw gives the dense gradient / W_t, up to
    the finite difference (YCoCg weights mix the loss's channels; the engine does not). The
    texel estimator needs hundreds of draws for a cosine of 0.95 (test_estimator_matches_dense_gradient)."""
    est, expected = _sampled_vs_dense(device, rng, 1, 1, central)
    rel = np.linalg.norm(est - expected) / np.linalg.norm(expected)
    print(f"central={central} sampled estimator, one draw: relative error {rel:.2e}")
    assert rel < (2e-3 if central else 2e-2)


def test_summed_channel_responses_are_unbiased(device, rng):
    """Summed responses (for maps whose channels mix in the engine) leave the other channels in
    each draw, with the per-channel signs taking them out on average."""
    one, expected = _sampled_vs_dense(device, np.random.default_rng(7), 2, 1, True)
    many, same = _sampled_vs_dense(device, np.random.default_rng(7), 2, 64, True)
    # The same problem (to the order of the float atomics in W_t, which on CUDA varies by run).
    np.testing.assert_allclose(same, expected, rtol=1e-5, atol=1e-7)
    assert _cosine(one, expected) < 0.95
    assert _cosine(many, expected) > 0.99
