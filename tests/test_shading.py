"""make_shade_kernel with every built-in shader and a custom one, post-processing funcs and the
supersampling downsample, against warptex/reference/shading.py (CPU)."""
import numpy as np
import pytest
import warp as wp

from warptex.kernels.shading import LightRig as KernelLightRig
from warptex.kernels.post import aces_filmic, downsample_box, srgb_decode, srgb_encode
from warptex.kernels.shading import (
    SHADER_NAMES,
    MaterialSample,
    SurfaceSample,
    make_shade_kernel,
    shader_by_name,
)
from warptex.lights import LightRig, default_light_rig
from warptex.reference import shading as ref
from warptex.texture_set import TextureSetBuffer
from warptex.textures import make_layout


@wp.func
def custom_shader(surface: SurfaceSample, view_dir: wp.vec3, lights: KernelLightRig,
                  material: MaterialSample) -> wp.vec3:
    """Half-Lambert on the first light, tinted by roughness and metallic."""
    w = 0.5 * wp.dot(surface.normal, lights.directions[0]) + 0.5
    return material.base_color * (w * w) + wp.vec3(material.roughness, material.metallic, 0.0) * 0.25


def custom_reference(n, v, dirs, colors, ambient, mat, env=None):
    w = 0.5 * (n @ dirs[0]) + 0.5
    extra = np.stack([mat["roughness"], mat["metallic"], np.zeros_like(w)], 1) * 0.25
    return mat["base_color"] * (w * w)[:, None] + extra


@wp.kernel(enable_backward=False)
def color_funcs_kernel(c: wp.array(dtype=wp.vec3), out: wp.array2d(dtype=wp.vec3)):
    i = wp.tid()
    out[0, i] = aces_filmic(c[i])
    out[1, i] = srgb_encode(c[i])
    out[2, i] = srgb_decode(c[i])


V, H, W = 2, 4, 5


@pytest.fixture
def scene(device, rng):
    """A hand-built G-buffer with 2 materials: base color only on 0, roughness only on 1,
    metallic only on 0, occlusion on 0, normal and emissive maps on 1 (tangent w = 0 on some
    pixels: no frame there); a quarter of the pixels are background."""
    p = V * H * W
    material = rng.integers(0, 2, p).astype(np.int32)
    material[rng.random(p) < 0.25] = -1
    position = rng.uniform(-1, 1, (p, 3)).astype(np.float32)
    cams = np.array([[0.2, 0.5, 4.0], [3.0, 1.0, -3.0]], np.float32)
    normal = rng.normal(size=(p, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    to_cam = cams[np.arange(p) // (H * W)] - position
    normal *= np.sign((normal * to_cam).sum(1, keepdims=True))  # two-sided: face the camera
    normal = normal.astype(np.float32)
    uv = rng.uniform(-1, 2, (p, 2)).astype(np.float32)
    uv_dx = (rng.normal(size=(p, 2)) * 0.1).astype(np.float32)
    uv_dy = (rng.normal(size=(p, 2)) * 0.1).astype(np.float32)
    tangent = np.cross(normal, rng.normal(size=(p, 3)))
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    tangent = np.concatenate([tangent, rng.choice([-1.0, 0.0, 1.0], (p, 1), p=[0.45, 0.1, 0.45])], 1).astype(np.float32)
    shapes = {"base_color": [(6, 5), None], "roughness": [None, (4, 4)], "metallic": [(3, 3), None],
              "normal": [None, (4, 6)], "occlusion": [(3, 4), None], "emissive": [None, (2, 3)]}
    maps, buffers = {}, {}
    for name, sh in shapes.items():
        layout = make_layout(name, sh)
        flat = rng.random(layout.size).astype(np.float32)
        if name == "roughness":
            flat = 0.3 + 0.7 * flat  # keep GGX peaks well conditioned in float32
        if name == "normal":  # tangent-space normals within 45 degrees of +z, as baked maps are
            flat = flat.reshape(-1, 3)
            flat[:, 2] = 0.85 + 0.15 * flat[:, 2]
            flat = flat.reshape(-1)
        buffers[name] = TextureSetBuffer(layout, device)
        buffers[name].upload(flat)
        maps[name] = ref.build_mips(flat, layout)
    factors = dict(
        base_color_factor=np.array([[0.9, 0.8, 1.0, 1.0], [0.3, 0.6, 0.2, 0.5]], np.float32),
        metallic_factor=np.array([0.8, 0.3], np.float32),
        roughness_factor=np.array([0.6, 1.0], np.float32),
        emissive_factor=np.array([[0.0, 0.0, 0.0], [0.05, 0.02, 0.0]], np.float32),
    )
    return dict(material=material, position=position, normal=normal, tangent=tangent, uv=uv, uv_dx=uv_dx,
                uv_dy=uv_dy, cams=cams, maps=maps, buffers=buffers, factors=factors, lights=default_light_rig())


def run_shade(scene, shader_func, device, exposure=0.0, tonemap=0, cache_mode=0, cache=None):
    s, f = scene, scene["factors"]
    arr = lambda a, t: wp.array(a, dtype=t, device=device)  # noqa: E731
    out = wp.zeros(V * H * W, dtype=wp.vec4, device=device)
    cache = cache if cache is not None else wp.zeros(1, dtype=wp.vec2, device=device)
    wp.launch(make_shade_kernel(shader_func), dim=V * H * W, device=device, inputs=[
        arr(s["material"], wp.int32), arr(s["position"], wp.vec3), arr(s["normal"], wp.vec3),
        arr(s["uv"], wp.vec2), arr(s["uv_dx"], wp.vec2), arr(s["uv_dy"], wp.vec2),
        arr(s["cams"], wp.vec3), H, W,
        *[s["buffers"][n].struct for n in ("base_color", "roughness", "metallic", "occlusion", "emissive")],
        arr(f["base_color_factor"], wp.vec4), arr(f["metallic_factor"], float),
        arr(f["roughness_factor"], float), arr(f["emissive_factor"], wp.vec3),
        s["lights"].to_warp(device), exposure, tonemap, cache, cache_mode, out])
    return out.numpy()


def reference_shade(scene, shader, exposure=0.0, tonemap=0):
    s = scene
    maps = {k: v for k, v in s["maps"].items() if k != "normal"}  # the G-buffer pass maps normals
    return ref.shade(s["material"], s["position"], s["normal"], s["uv"], s["uv_dx"], s["uv_dy"], s["cams"],
                     H, W, maps, lights=s["lights"], exposure=exposure, tonemap=tonemap, shader=shader,
                     **{k: v for k, v in s["factors"].items()})


@pytest.mark.parametrize("environment", ["studio", "none", "both"])
@pytest.mark.parametrize("name", SHADER_NAMES)
def test_builtin_shader_matches_reference(name, environment, scene, device):
    """studio: image-based lighting alone (the default rig); none: the point rig + ambient;
    both: point lights, ambient and the environment together."""
    if environment == "both":
        point = default_light_rig(environment="none")
        scene["lights"] = LightRig(point.directions, point.colors, point.ambient,
                                   environment=default_light_rig().environment)
    else:
        scene["lights"] = default_light_rig(environment=environment)
    got = run_shade(scene, shader_by_name(name), device, exposure=0.5)
    expected = reference_shade(scene, ref.SHADERS[name], exposure=0.5)
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-4)
    fg = scene["material"] >= 0
    assert np.all(got[~fg] == 0.0) and np.all(got[fg, 3] == 1.0)
    assert np.ptp(got[fg, :3]) > 0.1  # not a degenerate image


def test_custom_shader_and_aces_through_factory(scene, device):
    assert make_shade_kernel(custom_shader) is make_shade_kernel(custom_shader)  # cached
    scene["lights"] = default_light_rig(environment="none")  # the custom shader reads light 0
    got = run_shade(scene, custom_shader, device, exposure=1.0, tonemap=1)
    expected = reference_shade(scene, custom_reference, exposure=1.0, tonemap=1)
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-4)
    with pytest.raises(ValueError):
        shader_by_name("phong")
    assert shader_by_name(custom_shader) is custom_shader


def test_apply_normal_map_matches_reference(scene, device):
    """The G-buffer's normal mapping (once per camera batch): material 1's normal map through its
    tangent frames; material 0 (no map), background and w = 0 pixels keep their normal."""
    from warptex.kernels.gbuffer import apply_normal_map

    s = scene
    arr = lambda a, t: wp.array(a, dtype=t, device=device)  # noqa: E731
    normal = arr(s["normal"], wp.vec3)
    wp.launch(apply_normal_map, dim=V * H * W, device=device,
              inputs=[arr(s["material"], wp.int32), arr(s["tangent"], wp.vec4), arr(s["uv"], wp.vec2),
                      arr(s["uv_dx"], wp.vec2), arr(s["uv_dy"], wp.vec2), s["buffers"]["normal"].struct],
              outputs=[normal])
    got = normal.numpy()
    want = ref.apply_normal_map(s["material"], s["tangent"], s["uv"], s["uv_dx"], s["uv_dy"], s["maps"]["normal"],
                                s["normal"])
    np.testing.assert_allclose(got, want, atol=1e-5)
    mapped = (s["material"] == 1) & (s["tangent"][:, 3] != 0)
    kept = ~mapped
    assert mapped.sum() > 5 and np.abs(got[mapped] - s["normal"][mapped]).max() > 0.05
    np.testing.assert_array_equal(got[kept], s["normal"][kept])
    np.testing.assert_allclose(np.linalg.norm(got[mapped], axis=1), 1.0, atol=1e-5)


def test_color_funcs_match_reference(device, rng):
    c = np.concatenate([rng.uniform(0, 1, (60, 3)), rng.uniform(0, 8, (20, 3)),
                        rng.uniform(0, 0.005, (20, 3))]).astype(np.float32)
    out = wp.zeros((3, len(c)), dtype=wp.vec3, device=device)
    wp.launch(color_funcs_kernel, dim=len(c), device=device, inputs=[wp.array(c, dtype=wp.vec3, device=device), out])
    got = out.numpy()
    np.testing.assert_allclose(got[0], ref.aces_filmic(c), atol=1e-5)
    np.testing.assert_allclose(got[1], ref.srgb_encode(c), atol=1e-5)
    np.testing.assert_allclose(got[2], ref.srgb_decode(c), rtol=1e-6, atol=1e-5)
    x = rng.random(50)
    np.testing.assert_allclose(ref.srgb_decode(ref.srgb_encode(x)), x, atol=1e-12)


@pytest.mark.parametrize("k", [1, 3])
def test_downsample_matches_reference(k, device, rng):
    img = rng.random((2, 3 * k, 4 * k, 4)).astype(np.float32)
    img[rng.random(img.shape[:3]) < 0.3] = 0.0  # background samples
    out = wp.zeros(2 * 3 * 4, dtype=wp.vec4, device=device)
    wp.launch(downsample_box, dim=out.size, device=device,
              inputs=[wp.array(img.reshape(-1, 4), dtype=wp.vec4, device=device), k, 3, 4, out])
    np.testing.assert_allclose(out.numpy().reshape(2, 3, 4, 4), ref.downsample_box(img, k), atol=1e-6)


def test_sample_cache_modes_give_the_same_frame(scene, device):
    """Mode 1 stores the raw roughness / metallic samples, mode 2 shades from them: the frames
    are bit-identical to sampling every map (mode 0)."""
    func = shader_by_name("standard")
    plain = run_shade(scene, func, device)
    cache = wp.full(V * H * W, wp.vec2(-7.0, -7.0), dtype=wp.vec2, device=device)
    filled = run_shade(scene, func, device, cache_mode=1, cache=cache)
    np.testing.assert_array_equal(filled, plain)
    covered = scene["material"] >= 0
    assert (cache.numpy()[covered] != -7.0).all() and (cache.numpy()[~covered] == -7.0).all()
    np.testing.assert_array_equal(run_shade(scene, func, device, cache_mode=2, cache=cache), plain)
    # A stale cache is what mode 2 reads: the engine must only use it while the maps are unchanged.
    stale = wp.full(V * H * W, wp.vec2(0.9, 0.0), dtype=wp.vec2, device=device)
    assert np.abs(run_shade(scene, func, device, cache_mode=2, cache=stale) - plain).max() > 1e-3


def test_engine_sample_cache_follows_the_maps(device):
    from warptex.cameras import orbit_cameras
    from warptex.engine import Renderer
    from warptex.procedural import default_scene

    asset = default_scene(texture_size=48, stand=False)
    c, r = asset.bounding_sphere()
    cams = orbit_cameras(c, r, (20.0,), 2, 24, 24)
    engine = Renderer(asset, device=device)
    first = engine.render_numpy(cams)
    for _ in range(3):  # sample, fill the cache, read it
        np.testing.assert_array_equal(engine.render_numpy(cams), first)
    gb = next(s["gb"] for s in engine._batches.slots() if "gb" in s)
    assert gb.cache_versions == gb.last_versions  # the cache is in use
    rough = (0.2 + 0.6 * np.random.default_rng(0).random(engine.textures.layouts["roughness"].size)).astype(np.float32)
    expect = Renderer(asset, device=device).render_numpy(cams, {"roughness": rough})
    np.testing.assert_array_equal(engine.render_numpy(cams, {"roughness": rough}), expect)
    assert np.abs(expect - first).max() > 1e-3
    np.testing.assert_array_equal(engine.render_numpy(cams), first)  # the asset's map again
