"""kernels/sampling.py and warptex/texture_set.py against warptex/reference/shading.py (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels.sampling import TextureSet, sample_bilinear, sample_material_maps, sample_trilinear
from warptex.reference import shading as ref
from warptex.texture_set import TextureSetBuffer
from warptex.textures import make_layout


@wp.kernel(enable_backward=False)
def bilinear_kernel(
    ts: TextureSet,
    material: wp.array(dtype=wp.int32),
    level: wp.array(dtype=wp.int32),
    uv: wp.array(dtype=wp.vec2),
    out: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    out[i] = sample_bilinear(ts, material[i], level[i], uv[i])


@wp.kernel(enable_backward=False)
def trilinear_kernel(
    ts: TextureSet,
    material: wp.array(dtype=wp.int32),
    uv: wp.array(dtype=wp.vec2),
    uv_dx: wp.array(dtype=wp.vec2),
    uv_dy: wp.array(dtype=wp.vec2),
    out: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    out[i] = sample_trilinear(ts, material[i], uv[i], uv_dx[i], uv_dy[i])


@wp.kernel(enable_backward=False)
def material_maps_kernel(
    base: TextureSet,
    rough: TextureSet,
    metal: TextureSet,
    material: wp.array(dtype=wp.int32),
    uv: wp.array(dtype=wp.vec2),
    uv_dx: wp.array(dtype=wp.vec2),
    uv_dy: wp.array(dtype=wp.vec2),
    shared: wp.array(dtype=wp.vec3),
    separate: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    m = material[i]
    b, r, mt = sample_material_maps(base, rough, metal, m, uv[i], uv_dx[i], uv_dy[i])
    shared[2 * i] = b
    shared[2 * i + 1] = wp.vec3(r, mt, 0.0)
    separate[2 * i] = sample_trilinear(base, m, uv[i], uv_dx[i], uv_dy[i])
    separate[2 * i + 1] = wp.vec3(sample_trilinear(rough, m, uv[i], uv_dx[i], uv_dy[i])[0],
                                  sample_trilinear(metal, m, uv[i], uv_dx[i], uv_dy[i])[0], 0.0)


# Odd and degenerate sizes on purpose: 7x5 (odd both ways), none, 1x6 (clamped child), 8x8.
SHAPES = [(5, 7), None, (6, 1), (8, 8)]


def make_buffer(name, rng, device, shapes=SHAPES):
    layout = make_layout(name, shapes)
    flat = rng.random(layout.size).astype(np.float32)
    buf = TextureSetBuffer(layout, device)
    buf.upload(flat)
    return buf, ref.build_mips(flat, layout)


@pytest.mark.parametrize("name", ["base_color", "roughness"])
def test_mips_match_reference(name, device, rng):
    buf, (chain, mip) = make_buffer(name, rng, device)
    np.testing.assert_allclose(buf.numpy(), chain, rtol=0, atol=1e-6)
    assert buf.max_levels == 4 and list(mip.levels) == [3, 0, 3, 4]
    # Uploading from a device array gives the same chain.
    buf2 = TextureSetBuffer(buf.layout, device)
    buf2.upload(wp.array(chain[: buf.layout.size].astype(np.float32), dtype=float, device=device))
    np.testing.assert_allclose(buf2.numpy(), chain, rtol=0, atol=1e-6)


def test_mips_a_few_levels_a_launch_are_the_level_by_level_chain(device, rng):
    """build_mip_levels makes up to MIP_LEVELS_PER_LAUNCH levels a launch (one a launch from a
    large source level), each texel by the sums a launch per level takes, in their order: the
    chain is the float32 reference's bit for bit, on chains of more levels than one launch
    makes, odd sizes and 1-texel-wide levels included."""
    from warptex.kernels.sampling import MIP_LEVELS_PER_LAUNCH

    assert MIP_LEVELS_PER_LAUNCH > 1
    for name in ("base_color", "roughness"):
        layout = make_layout(name, [(300, 1000), (33, 1), None, (1, 19), (64, 64)])
        flat = rng.random(layout.size).astype(np.float32)
        buf = TextureSetBuffer(layout, device)
        launches = buf.mip_launches()
        assert launches[0] == (1, 1) and (2, MIP_LEVELS_PER_LAUNCH) in launches  # both kinds of launch
        assert sum(count for _, count in launches) == buf.max_levels - 1
        buf.upload(flat)
        chain32, mip = ref.build_mips(flat, layout, np.float32)
        np.testing.assert_array_equal(buf.numpy(), chain32)
        np.testing.assert_allclose(buf.numpy(), ref.build_mips(flat, layout)[0], rtol=0, atol=1e-6)


def test_mip_launches_at_the_papers_map(device):
    """A 2048^2 map: levels 1 and 2 a launch each (their sources are 2048^2 and 1024^2), then
    two a launch: 7 launches instead of 11."""
    buf = TextureSetBuffer(make_layout("base_color", [(2048, 2048)]), device)
    assert buf.mip_launches() == [(1, 1), (2, 1), (3, 2), (5, 2), (7, 2), (9, 2), (11, 1)]


def random_queries(rng, n, mip):
    material = rng.integers(-1, len(mip.levels), n).astype(np.int32)
    uv = rng.uniform(-2.0, 3.0, (n, 2)).astype(np.float32)  # wraps several times
    return material, uv


@pytest.mark.parametrize("name", ["base_color", "metallic"])
def test_bilinear_matches_reference(name, device, rng):
    buf, (chain, mip) = make_buffer(name, rng, device)
    n = 400
    material, uv = random_queries(rng, n, mip)
    level = rng.integers(0, 5, n).astype(np.int32)  # includes levels past the chain (clamped)
    out = wp.zeros(n, dtype=wp.vec3, device=device)
    wp.launch(bilinear_kernel, dim=n, device=device, inputs=[
        buf.struct, wp.array(material, device=device), wp.array(level, device=device),
        wp.array(uv, dtype=wp.vec2, device=device), out])
    expected = ref.sample_bilinear(chain, mip, material, level, uv)
    np.testing.assert_allclose(out.numpy(), expected, rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", ["base_color", "roughness"])
def test_trilinear_matches_reference(name, device, rng):
    buf, (chain, mip) = make_buffer(name, rng, device)
    n = 400
    material, uv = random_queries(rng, n, mip)
    # Footprints from far below a texel (level 0) to the whole texture (last level), any direction.
    scale = 10.0 ** rng.uniform(-1.8, 0.3, (n, 1))
    uv_dx = (rng.normal(size=(n, 2)) * scale).astype(np.float32)
    uv_dy = (rng.normal(size=(n, 2)) * scale).astype(np.float32)
    uv_dx[:5] = 0.0
    uv_dy[:5] = 0.0
    out = wp.zeros(n, dtype=wp.vec3, device=device)
    wp.launch(trilinear_kernel, dim=n, device=device, inputs=[
        buf.struct, wp.array(material, device=device), wp.array(uv, dtype=wp.vec2, device=device),
        wp.array(uv_dx, dtype=wp.vec2, device=device), wp.array(uv_dy, dtype=wp.vec2, device=device), out])
    expected = ref.sample_trilinear(chain, mip, material, uv, uv_dx, uv_dy)
    np.testing.assert_allclose(out.numpy(), expected, rtol=0, atol=1e-5)
    lam = ref.mip_lambda(mip, material, uv_dx.astype(np.float64), uv_dy.astype(np.float64))
    assert (lam % 1 > 0).sum() > n // 6 and (lam == 0).sum() > n // 6  # blends actually exercised


def test_empty_layout_gives_valid_struct(device, rng):
    buf = TextureSetBuffer(make_layout("roughness", [None, None]), device)
    buf.upload(np.zeros(0, np.float32))
    assert buf.levels.numpy().tolist() == [0, 0]
    n = 8
    out = wp.zeros(n, dtype=wp.vec3, device=device)
    uv = wp.array(rng.random((n, 2)).astype(np.float32), dtype=wp.vec2, device=device)
    wp.launch(trilinear_kernel, dim=n, device=device, inputs=[
        buf.struct, wp.array(np.arange(n, dtype=np.int32) % 2, device=device), uv, uv, uv, out])
    np.testing.assert_array_equal(out.numpy(), 1.0)


def test_material_maps_sampler_is_the_three_trilinear_samples(device, rng):
    """The shared-taps sampler of the shading kernel returns exactly (bit for bit) the three
    separate trilinear samples: maps of the same size (shared), of other sizes, absent ones."""
    base_shapes = [(8, 8), (5, 7), None, (8, 8), (16, 4)]
    rough_shapes = [(8, 8), (5, 7), (4, 4), None, (8, 8)]
    metal_shapes = [(4, 4), (5, 7), None, (8, 8), (16, 4)]
    sets = []
    for name, shapes in (("base_color", base_shapes), ("roughness", rough_shapes), ("metallic", metal_shapes)):
        layout = make_layout(name, shapes)
        buf = TextureSetBuffer(layout, device)
        buf.upload(rng.uniform(0, 1, layout.size).astype(np.float32))
        sets.append(buf)
    n = 400
    material = rng.integers(-1, len(base_shapes), n).astype(np.int32)
    uv = rng.uniform(-1.5, 2.5, (n, 2)).astype(np.float32)
    scale = (2.0 ** rng.uniform(-3, 4, n) / 8).astype(np.float32)
    uv_dx = np.stack([scale, scale * rng.uniform(-0.5, 0.5, n)], 1).astype(np.float32)
    uv_dy = np.stack([scale * rng.uniform(-0.5, 0.5, n), scale], 1).astype(np.float32)
    shared = wp.zeros(2 * n, dtype=wp.vec3, device=device)
    separate = wp.zeros(2 * n, dtype=wp.vec3, device=device)
    wp.launch(material_maps_kernel, dim=n, device=device,
              inputs=[*(b.struct for b in sets), wp.array(material, dtype=wp.int32, device=device),
                      wp.array(uv, dtype=wp.vec2, device=device), wp.array(uv_dx, dtype=wp.vec2, device=device),
                      wp.array(uv_dy, dtype=wp.vec2, device=device)], outputs=[shared, separate])
    np.testing.assert_array_equal(shared.numpy(), separate.numpy())
    assert np.unique(shared.numpy()[1::2, 0]).size > 50  # real samples, not the 1.0 fallback
