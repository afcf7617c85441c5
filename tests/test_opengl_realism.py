"""The OpenGL engine's normal, occlusion and emissive maps and image-based lighting (EGL on Mesa's
llvmpipe here): a normal-mapped quad against numpy, the white furnace, and its frames of a
normal-mapped, emissive, occluded asset under the studio against the Warp engine's."""
import numpy as np
import pytest
from test_ibl import env_only, front_camera, quad_scene, sphere_scene, white_material

import warptex as wt
from warptex.bench import bumpy_normal_map
from warptex.engines import make_engine
from warptex.errors import WarptexError
from warptex.lights import Environment, LightRig, default_light_rig
from warptex.metrics import psnr

MIN_PSNR = 45.0
"""Warp vs OpenGL on the realism asset (sRGB, object pixels): measured 57.3-57.7 dB on llvmpipe
(the rest is the hardware's level of detail and filtering, as for the plain maps). An engine
that drops any one of the features lands at 5-22 dB (normal map 21.6, occlusion 21.9, emissive
5.4, the point rig instead of the studio 22.1, the bitangent sign flipped 18.8), so 45 dB
separates the two with room for other drivers' LOD and filter precision."""


@pytest.fixture(scope="module", autouse=True)
def gl():
    """Skip only where no OpenGL context can be made (no EGL / Mesa / moderngl)."""
    from warptex.engines.opengl.context import gl_context

    try:
        gl_context()
    except WarptexError as exc:
        pytest.skip(str(exc))


@pytest.mark.parametrize("tangent_normal, mirrored", [((0.5, 0.0, 0.866), False), ((-0.3, -0.4, 0.866), False),
                                                      ((0.0, 0.6, 0.8), True), ((0.5, 0.3, 0.812), True)])
def test_normal_mapped_quad_shades_as_its_tangent_space_normal(tangent_normal, mirrored, device):
    """A constant normal map, one directional light, Lambert: max(n.l, 0) with n = T x + B y + N z,
    T along +u, B = +y (up the image). Mirrored uvs (u along -x) make T = -x with w = -1, and B
    must stay +y: the bitangent sign is read as the Warp engine reads it."""
    tn = np.asarray(tangent_normal) / np.linalg.norm(tangent_normal)
    mat = white_material(normal=np.tile((tn + 1) / 2, (8, 8, 1)).astype(np.float32),
                         base_color=np.ones((4, 4, 3), np.float32))
    scene = quad_scene(mat)
    tangent_x = 1.0
    if mirrored:
        scene.uvs[..., 0] = 1.0 - scene.uvs[..., 0]
        tangent_x = -1.0
    light = np.array([0.6, 0.3, 0.74]) / np.linalg.norm([0.6, 0.3, 0.74])
    rig = LightRig(light[None], np.ones((1, 3)), np.zeros(3))
    img = make_engine("opengl", scene, shader="lambert", lights=rig, device=device).render(front_camera(size=32))[0]
    np.testing.assert_array_equal(scene.tangents[..., 3], -1.0 if mirrored else 1.0)
    world = np.array([tangent_x * tn[0], tn[1], tn[2]])
    on = img[..., 3] == 1.0
    assert on.sum() > 200
    np.testing.assert_allclose(img[on][:, :3], max(float(world @ light), 0.0), atol=2e-3)


def test_occlusion_and_emissive_on_a_quad(device):
    """Occlusion scales the indirect (environment) term only, emissive (map x factor) is added."""
    env = Environment(np.ones((32, 64, 3), np.float32))
    light = np.array([0.0, 0.0, 1.0])
    rig = LightRig(light[None], np.full((1, 3), 0.5), np.zeros(3), environment=env)
    mat = white_material(base_color=np.ones((4, 4, 3), np.float32), occlusion=np.full((4, 4), 0.25, np.float32),
                         emissive=np.tile([0.1, 0.2, 0.0], (4, 4, 1)).astype(np.float32),
                         emissive_factor=np.array([1.0, 0.5, 1.0], np.float32))
    img = make_engine("opengl", quad_scene(mat), shader="lambert", lights=rig, device=device).render(
        front_camera(size=32))[0]
    on = img[..., 3] == 1.0
    # white environment: irradiance 1 (times occlusion 0.25); the light: 0.5; emissive (0.1, 0.1, 0)
    np.testing.assert_allclose(img[on][:, :3], np.broadcast_to([0.85, 0.85, 0.75], (on.sum(), 3)), atol=2e-3)


@pytest.mark.parametrize("shader, kw", [("lambert", {}), ("standard", dict(metallic_factor=1.0, roughness_factor=0.0)),
                                         ("standard", dict(metallic_factor=0.0, roughness_factor=1.0))])
def test_white_furnace(shader, kw, device):
    """A uniform white environment on a white sphere: 1.0 for Lambert (SH9 irradiance) and for a
    smooth metal (F0 = 1, A + B = 1 in the split-sum table); a rough dielectric its diffuse 1
    plus a specular term in (0, 0.1). Each equal to the Warp engine's pixel (the same tables)."""
    env = Environment(np.ones((32, 64, 3), np.float32))
    scene = sphere_scene(white_material(**kw))
    img = make_engine("opengl", scene, shader=shader, lights=env_only(env), device=device).render(front_camera())
    warp = make_engine("warp", scene, shader=shader, lights=env_only(env), device=device).render_numpy(front_camera())
    on = (img[..., 3] == 1.0) & (warp[..., 3] == 1.0)
    assert on.sum() > 500
    rgb = img[on][:, :3]
    if kw.get("metallic_factor", 1.0) == 0.0:
        assert np.all(rgb > 1.0) and np.all(rgb < 1.1)
    else:
        np.testing.assert_allclose(rgb, 1.0, atol=2e-3)
    np.testing.assert_allclose(rgb, warp[on][:, :3], atol=1e-4)


def realism_asset():
    """The bundled box with a bump normal map, an emissive stripe pattern and an occlusion map."""
    scene = wt.default_scene(texture_size=64, stand=False)
    mat = scene.materials[0]
    y, x = np.mgrid[0:64, 0:64] / 64.0
    mat.normal = bumpy_normal_map(64)
    mat.emissive = np.stack([0.4 * (x > 0.7), 0.2 * (y > 0.7), 0.0 * x], -1).astype(np.float32)
    mat.emissive_factor = np.ones(3, np.float32)  # the loader's rule: the factor baked into the map
    mat.occlusion = (0.4 + 0.6 * np.sin(3 * np.pi * x) ** 2).astype(np.float32)
    return scene


def test_frames_match_the_warp_engine_under_the_studio(device):
    """Same asset, cameras and the default rig (the studio environment) in both engines."""
    scene = realism_asset()
    center, radius = scene.bounding_sphere()
    cams = wt.fibonacci_cameras(center, radius, count=3, width=64, height=64)
    warp = make_engine("warp", scene, shader="standard", device=device)
    gl = make_engine("opengl", scene, shader="standard", device=device)
    assert gl.lights.environment is not None and gl.lights.environment.name == warp.lights.environment.name
    a = np.asarray(warp.render_numpy(cams))
    b = gl.render(cams)
    assert (a[..., 3] != b[..., 3]).mean() < 0.002
    on = (a[..., 3] > 0) & (b[..., 3] > 0)  # silhouettes of one engine only are not compared
    value = psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1), mask=on)
    print(f"normal + emissive + occlusion, studio: PSNR OpenGL vs Warp {value:.2f} dB")
    assert value > MIN_PSNR
    # the point rig instead: still the same frames as the Warp engine's with that rig
    rig = default_light_rig("none")
    a = np.asarray(make_engine("warp", scene, shader="standard", lights=rig, device=device).render_numpy(cams))
    b = make_engine("opengl", scene, shader="standard", lights=rig, device=device).render(cams)
    assert psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1), mask=on) > MIN_PSNR


def test_emissive_is_optimizable_in_opengl(device):
    """maps=("emissive",) through the OpenGL engine: the uv map reports the emissive sampler's
    level of detail, and the map moves towards the targets' emission."""
    from warptex.config import preset
    from warptex.optimize import optimize

    def quad(emissive_value):
        return quad_scene(white_material(base_color=np.full((8, 8, 3), 0.2, np.float32),
                                         emissive=np.full((8, 8, 3), emissive_value, np.float32),
                                         emissive_factor=np.ones(3, np.float32)))

    cams = front_camera(size=32)
    target = make_engine("opengl", quad(0.6), shader="unlit", device=device).render(cams)
    engine = make_engine("opengl", quad(0.2), shader="unlit", device=device)
    assert set(engine.textures.names()) == {"base_color", "emissive"}
    lod = engine.uv_map(cams).lod
    np.testing.assert_array_equal(lod["emissive"].numpy(), lod["base_color"].numpy())  # same 8 x 8 chain
    config = preset("plain", steps=30, maps=("emissive",), texture_lr=2e-2, lr_decay=1.0)
    result = optimize(engine, cams, target[..., :3], target[..., 3], config=config)
    np.testing.assert_array_equal(result.textures["base_color"], engine.textures["base_color"])
    assert 0.35 < result.textures["emissive"].mean() < 0.8
