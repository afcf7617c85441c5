"""For each real engine (Warp, OpenGL on the CPU: Mesa's llvmpipe), the scatter is the transpose
of that engine's own sampling: held against a dense finite-difference Jacobian measured through
the engine's `render`, with the engine's own `uv_map` (and its reported level of detail)."""
import dataclasses

import numpy as np
import pytest
import warp as wp

import warptex as wt
from warptex.engines import make_engine
from warptex.estimator import FiniteDifferenceEstimator
from warptex.lights import default_light_rig
from warptex.reference.gradient import rademacher

TEXTURE, TILING, RES, VIEWS = 8, 16.0, 48, 2
SEED, MAP_ID = 7, 0
POINT_RIG = default_light_rig("none")  # both engines the same rig, the one these tolerances were measured with


def tiled_scene(shape=(TEXTURE, TEXTURE)):
    """The bundled box with an 8x8 base colour tiled 16 times per island: minified (lod 0..2) and
    magnified pixels, the wrap seam everywhere, and a dense Jacobian of only 64 renders."""
    scene = wt.default_scene(texture_size=48, stand=False)
    rng = np.random.default_rng(3)
    m = scene.materials[0]
    m.base_color = rng.uniform(0.2, 0.8, shape + (3,)).astype(np.float32)
    m.roughness = rng.uniform(0.3, 0.8, (TEXTURE, TEXTURE)).astype(np.float32)
    m.metallic = np.zeros((TEXTURE, TEXTURE), np.float32)
    scene.uvs = (scene.uvs * TILING).astype(np.float32)
    return scene


def dense_jacobian(engine, cameras, texels, h=0.5):
    """J [P, texels]: d (red channel of pixel p) / d (texel t), forward differences through the
    engine (exact: unlit, no tone curve, HDR frame, so the frame is linear in base colour; each
    channel of a texel moves only the same channel of a pixel)."""
    n = texels.size // 3
    before = np.asarray(engine.render(cameras, {"base_color": texels}), np.float64).reshape(-1, 4)[:, 0]
    jac = np.zeros((before.size, n))
    for i in range(n):
        bumped = texels.copy()
        bumped[3 * i:3 * i + 3] += h
        jac[:, i] = (np.asarray(engine.render(cameras, {"base_color": bumped}), np.float64).reshape(-1, 4)[:, 0]
                     - before) / h
    return jac


@pytest.fixture(scope="module")
def setup():
    scene = tiled_scene()
    center, radius = scene.bounding_sphere()
    return scene, wt.fibonacci_cameras(center, radius, count=VIEWS, width=RES, height=RES)


def _cosine(a, b):
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


@pytest.mark.parametrize("engine_name", ["warp", "opengl"])
def test_scatter_is_the_transpose_of_the_engine(engine_name, setup, device):
    scene, cameras = setup
    engine = make_engine(engine_name, scene, shader="unlit", lights=POINT_RIG, device=device)
    layout = engine.textures.layouts["base_color"]
    texels = engine.textures["base_color"].copy()
    n = texels.size // 3
    uvm = engine.uv_map(cameras)
    material = uvm.material.numpy()
    lod = uvm.lod["base_color"].numpy()
    assert np.percentile(lod[material >= 0], 90) > 1.0 and (lod[material >= 0] < 0.5).mean() > 0.2
    jac = dense_jacobian(engine, cameras, texels)
    P = jac.shape[0]
    weight = (material >= 0).astype(np.float32)
    w_arr = wp.array(weight, dtype=float, device=device)

    # The linear shortcut below is the engine's own response: one real perturbed render.
    z0 = rademacher(SEED, 0, MAP_ID, np.arange(3 * n)).astype(np.float64).reshape(n, 3)
    eps = 1e-2
    moved = np.asarray(engine.render(cameras, {"base_color": (texels + eps * z0.reshape(-1)).astype(np.float32)}),
                       np.float64).reshape(-1, 4)[:, :3]
    still = np.asarray(engine.render(cameras, {"base_color": texels}), np.float64).reshape(-1, 4)[:, :3]
    np.testing.assert_allclose((moved - still) / eps, jac @ z0, atol=2e-3)

    # 1. The scatter's footprint weights are the engine's: S^T w = J^T w for signed random pixel
    # weights w (the weight accumulation is linear in w), which sees every pixel's own footprint.
    def transposed(uv_map, w):
        probe = FiniteDifferenceEstimator(uv_map, {"base_color": layout}, P, device, estimator="texel")
        zero = wp.zeros(P, dtype=float, device=device)
        probe.texture_gradient("base_color", zero, wp.array(w, dtype=float, device=device), SEED, 0, MAP_ID)
        return probe.maps["base_color"].grad_weight.numpy()[:n].astype(np.float64)

    rng = np.random.default_rng(0)
    signed = (rng.normal(size=P) * weight).astype(np.float32)
    cos_w = _cosine(transposed(uvm, signed), jac.T @ signed)

    # 2. Averaged over draws the estimate is the dense gradient / W_t (the fast path after step 0).
    estimator = FiniteDifferenceEstimator(uvm, {"base_color": layout}, P, device, estimator="texel")
    g = (still - 0.3 + 0.2 * rng.normal(size=still.shape)) * weight[:, None]  # a loss gradient dL/dI
    dense = (jac.T @ g).reshape(-1)  # [n*3] d L / d texel, channel-interleaved

    def respond(step):
        z = rademacher(SEED, step, MAP_ID, np.arange(3 * n)).astype(np.float64).reshape(n, 3)
        return wp.array(((jac @ z) * g).sum(1).astype(np.float32), dtype=float, device=device)

    draws = 800
    acc = np.zeros(3 * n)
    for step in range(draws):
        acc += estimator.texture_gradient("base_color", respond(step), w_arr, SEED, step, MAP_ID).numpy()
    w_texel = np.repeat(estimator.maps["base_color"].grad_weight.numpy()[:n].astype(np.float64), 3)
    expected = np.where(w_texel > 0, dense / np.maximum(w_texel, 1e-30), 0.0)
    cos = _cosine(acc / draws, expected)
    print(f"{engine_name}: S^T w vs J^T w cosine {cos_w:.6f}; estimator ({draws} draws) vs dense cosine {cos:.4f}")
    assert cos_w > 0.999
    assert cos >= 0.98

    # 2b. The sampled estimator (the default): ONE real perturbed render, every texel moved by the
    # same eps * zeta_c, gives the dense gradient / W_t, with this engine's own sampler.
    sampled = FiniteDifferenceEstimator(uvm, {"base_color": layout}, P, device)
    zeta = rademacher(SEED, 0, MAP_ID, np.arange(3)).astype(np.float64)
    up = np.asarray(engine.render(cameras, {"base_color": (texels.reshape(n, 3) + eps * zeta).reshape(-1)
                                            .astype(np.float32)}), np.float64).reshape(-1, 4)[:, :3]
    r = (g * (up - still) / eps * weight[:, None]).astype(np.float32)
    one = sampled.texture_gradient("base_color", wp.array(r, dtype=wp.vec3, device=device), w_arr, SEED, 0,
                                   MAP_ID).numpy().astype(np.float64)
    w_sampled = np.repeat(sampled.maps["base_color"].grad_weight.numpy()[:n].astype(np.float64), 3)
    np.testing.assert_allclose(w_sampled, w_texel, rtol=1e-5, atol=1e-6)
    cos_one = _cosine(one, expected)
    print(f"{engine_name}: sampled estimator, one draw, vs dense cosine {cos_one:.6f}")
    assert cos_one > 0.999

    # 3. The test can fail: a uv map whose lod is one level coarser than the sampler's.
    shifted = dataclasses.replace(uvm, lod={"base_color": wp.array(lod + 1.0, dtype=float, device=device)})
    cos_shifted = _cosine(transposed(shifted, signed), jac.T @ signed)
    print(f"{engine_name}: with lod + 1, S^T w vs J^T w cosine {cos_shifted:.4f}")
    assert cos_shifted < 0.95


def test_odd_sized_maps_are_transposed_too(setup, device):
    """Drivers filter odd mip sizes their own way; the OpenGL engine uploads the 2x2 box chain
    the scatter transposes there (Mesa's own filter gave cosine 0.81 on this 9 x 7 map)."""
    from warptex.engines.opengl import box_mip_chain
    from warptex.texture_set import TextureSetBuffer

    _, cameras = setup
    engine = make_engine("opengl", tiled_scene((7, 9)), shader="unlit", lights=POINT_RIG, device=device)
    layout = engine.textures.layouts["base_color"]
    texels = engine.textures["base_color"].copy()
    # The chain is the Warp engine's, level for level.
    buffer = TextureSetBuffer(layout, device)
    buffer.upload(texels)
    np.testing.assert_allclose(np.concatenate([a.reshape(-1) for a in box_mip_chain(texels.reshape(7, 9, 3))]),
                               buffer.numpy(), rtol=1e-6, atol=1e-7)
    uvm = engine.uv_map(cameras)
    jac = dense_jacobian(engine, cameras, texels)
    P, n = jac.shape
    signed = (np.random.default_rng(1).normal(size=P) * (uvm.material.numpy() >= 0)).astype(np.float32)
    probe = FiniteDifferenceEstimator(uvm, {"base_color": layout}, P, device, estimator="texel")
    probe.texture_gradient("base_color", wp.zeros(P, dtype=float, device=device),
                           wp.array(signed, dtype=float, device=device), SEED, 0, MAP_ID)
    weights = probe.maps["base_color"].grad_weight.numpy()[:n].astype(np.float64)
    assert _cosine(weights, jac.T @ signed) > 0.999
