"""Image-based lighting and the asset's normal / occlusion / emissive maps through the whole
engine (CPU): white furnace, mirror sphere, a normal-mapped quad, emissive factor and map, the
environment files and tables."""
import numpy as np
import pytest

from warptex.cameras import Cameras, look_at
from warptex.engine import Renderer
from warptex.errors import WarptexError
from warptex.lights import (
    Environment,
    LightRig,
    default_light_rig,
    equirect_directions,
    load_environment,
    prefilter_ggx,
    sh9_basis,
    sh9_irradiance_coefficients,
    split_sum_table,
)
from warptex.radiance_hdr import encode_hdr, read_hdr
from warptex.reference import shading as ref
from warptex.scene import Material, Scene
from warptex.tangents import compute_tangents


def sphere_scene(material: Material, rings=48, segments=96) -> Scene:
    """A unit UV sphere at the origin with smooth (analytic) corner normals and glTF uvs."""
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    pos = np.stack([np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)], -1).reshape(-1, 3)
    uv = np.stack([p / (2 * np.pi), t / np.pi], -1).reshape(-1, 2)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    area = np.linalg.norm(np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]]), axis=1)
    tris = tris[area > 1e-9]
    n = len(tris)
    return Scene(positions=pos.astype(np.float32), triangles=tris.astype(np.int32),
                 uvs=uv[tris].astype(np.float32), normals=pos[tris].astype(np.float32),
                 material_ids=np.zeros(n, np.int32), has_uv=np.full(n, material.has_maps()), materials=[material])


def quad_scene(material: Material) -> Scene:
    """A 2 x 2 quad in the z = 0 plane facing +z, u along +x, glTF v down the image (-y)."""
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    tris = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    return Scene(positions=pos, triangles=tris, uvs=uv[tris], normals=np.tile([0, 0, 1.0], (2, 3, 1)).astype(np.float32),
                 material_ids=np.zeros(2, np.int32), has_uv=np.ones(2, bool), materials=[material])


def front_camera(size=48, distance=3.0, fov=40.0) -> Cameras:
    f = 0.5 * size / np.tan(np.radians(fov) / 2)
    return Cameras(look_at([[0.0, 0.0, distance]], [0.0, 0.0, 0.0]), f, f, size / 2, size / 2, size, size,
                   near=0.1, far=10.0)


def env_only(environment) -> LightRig:
    return LightRig(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(3), environment=environment)


def white_material(**kw) -> Material:
    return Material(base_color_factor=np.ones(4, np.float32), **kw)


@pytest.mark.parametrize("shader, kw", [("lambert", {}), ("standard", dict(metallic_factor=0.0, roughness_factor=1.0)),
                                         ("standard", dict(metallic_factor=1.0, roughness_factor=0.0))])
def test_white_furnace(shader, kw, device):
    """A uniform white environment on a white surface: 1.0 for Lambert and for a smooth metal
    (F0 = 1, A + B = 1); a rough dielectric gets its diffuse 1 plus a specular term in (0, 0.1)."""
    env = Environment(np.ones((32, 64, 3), np.float32))
    img = Renderer(sphere_scene(white_material(**kw)), shader=shader, lights=env_only(env),
                   device=device).render_numpy(front_camera())
    on = img[..., 3] == 1.0
    assert on.sum() > 500
    rgb = img[on][:, :3]
    if kw.get("metallic_factor", 1.0) == 0.0:
        assert np.all(rgb > 1.0) and np.all(rgb < 1.1)  # diffuse 1 + the dielectric's reflection
    else:
        np.testing.assert_allclose(rgb, 1.0, atol=2e-3)
    # half the intensity, half the light
    half = Renderer(sphere_scene(white_material(**kw)), shader=shader,
                    lights=env_only(load_environment(env, 0.5)), device=device).render_numpy(front_camera())
    np.testing.assert_allclose(half[on][:, :3], 0.5 * rgb, rtol=1e-5)


def direction_environment(h=128, w=256):
    """Radiance that encodes its own direction: (d + 1) / 2 (a mirror shows where it looks)."""
    return (0.5 * (equirect_directions(h, w)[0] + 1.0)).astype(np.float32)


def test_mirror_sphere_reflects_the_environment(device):
    """A smooth metal sphere (F0 = 1, roughness 0) shows, at each pixel, the environment in the
    direction reflect(-view, normal) of the analytic sphere hit."""
    env = Environment(direction_environment())
    cams = front_camera(size=64)
    img = Renderer(sphere_scene(white_material(metallic_factor=1.0, roughness_factor=0.0)), shader="standard",
                   lights=env_only(env), device=device).render_numpy(cams)[0]
    eye = np.array([0.0, 0.0, 3.0])
    ys, xs = np.mgrid[0:64, 0:64]
    f = float(cams.fx[0])
    ray = np.stack([(xs + 0.5 - 32) / f, -(ys + 0.5 - 32) / f, -np.ones_like(xs, float)], -1)
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    b = ray @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc > 0.05  # well inside the silhouette, away from the facets' edge
    t = -b - np.sqrt(np.maximum(disc, 0))
    n = eye + t[..., None] * ray
    r = ray - 2 * np.sum(ray * n, -1, keepdims=True) * n
    inside = hit & (img[..., 3] == 1.0)
    assert inside.sum() > 1000
    seen = img[inside][:, :3] * 2.0 - 1.0  # the direction the pixel shows
    cos = np.sum(seen / np.linalg.norm(seen, axis=1, keepdims=True) * r[inside], axis=1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 4.0
    # the centre pixel looks straight back at the camera: the environment's +z
    assert seen[np.argmin(np.hypot(xs[inside] - 31.5, ys[inside] - 31.5))] @ [0, 0, 1] > 0.95


@pytest.mark.parametrize("tangent_normal", [(0.5, 0.0, 0.866), (0.0, 0.6, 0.8), (-0.3, -0.4, 0.866)])
def test_normal_mapped_quad_shades_as_its_tangent_space_normal(tangent_normal, device):
    """A constant normal map on a quad lit by one directional light (no environment): Lambert
    shows max(n.l, 0) with n = T x + B y + N z, T = +x (u), B = +y (up the image)."""
    tn = np.asarray(tangent_normal) / np.linalg.norm(tangent_normal)
    mat = white_material(normal=np.tile((tn + 1) / 2, (8, 8, 1)).astype(np.float32), base_color=np.ones((4, 4, 3), np.float32))
    scene = quad_scene(mat)
    light = np.array([0.6, 0.3, 0.74]) / np.linalg.norm([0.6, 0.3, 0.74])
    rig = LightRig(light[None], np.ones((1, 3)), np.zeros(3))
    img = Renderer(scene, shader="lambert", lights=rig, device=device).render_numpy(front_camera(size=32))[0]
    on = img[..., 3] == 1.0
    assert on.sum() > 200
    np.testing.assert_allclose(scene.tangents[..., :3], np.tile([1.0, 0, 0], (2, 3, 1)), atol=1e-6)
    np.testing.assert_array_equal(scene.tangents[..., 3], 1.0)
    np.testing.assert_allclose(img[on][:, :3], max(float(tn @ light), 0.0), atol=2e-3)
    # without the map: the flat quad
    flat = Renderer(quad_scene(white_material(base_color=np.ones((4, 4, 3), np.float32))), shader="lambert",
                    lights=rig, device=device).render_numpy(front_camera(size=32))[0]
    np.testing.assert_allclose(flat[on][:, :3], light[2], atol=2e-3)


def test_tangents_follow_the_uv_layout():
    """Mirrored / rotated UVs: T follows +u and w flips where the layout is mirrored."""
    mat = white_material(normal=np.full((2, 2, 3), 0.5, np.float32))
    scene = quad_scene(mat)
    mirrored = scene.uvs.copy()
    mirrored[..., 0] = 1.0 - mirrored[..., 0]
    t = compute_tangents(scene.positions, scene.triangles, mirrored, scene.normals)
    np.testing.assert_allclose(t[..., :3], np.tile([-1.0, 0, 0], (2, 3, 1)), atol=1e-6)
    np.testing.assert_array_equal(t[..., 3], -1.0)  # B = cross(N, T) * w = +y still
    rotated = scene.uvs[..., ::-1].copy()  # u runs down the quad (-y), v to the right
    t = compute_tangents(scene.positions, scene.triangles, rotated, scene.normals)
    np.testing.assert_allclose(t[..., :3], np.tile([0.0, -1, 0], (2, 3, 1)), atol=1e-6)


def test_emissive_factor_needs_its_map(device):
    """WaterBottle-like: factor [1, 1, 1] with a mostly black emissive map is mostly dark, not
    white; the lit part of the map shows through the unlit shader."""
    emissive = np.zeros((16, 16, 3), np.float32)
    emissive[:, :4] = [1.0, 0.5, 0.0]  # a strip at u < 0.25
    mat = white_material(base_color=np.full((16, 16, 3), 0.1, np.float32), emissive=emissive,
                         emissive_factor=np.ones(3, np.float32))
    img = Renderer(quad_scene(mat), shader="unlit", device=device).render_numpy(front_camera(size=32))[0]
    on = img[..., 3] == 1.0
    cols = np.arange(32)[None, :]
    lit = on & (cols > 2) & (cols < 8)
    dark = on & (cols > 14) & (cols < 26)  # (the right edge blends with texel 0: wrap addressing)
    np.testing.assert_allclose(img[dark][:, :3], 0.1, atol=1e-5)
    assert np.all(img[lit][:, 0] > 0.9) and dark.sum() > lit.sum()


def test_occlusion_darkens_only_indirect_light(device):
    """Occlusion 0.25 scales the environment's contribution and leaves the direct light alone."""
    base = dict(base_color=np.ones((4, 4, 3), np.float32))
    env = Environment(np.full((16, 32, 3), 0.5, np.float32))
    light = np.array([[0.0, 0.0, 1.0]])
    rig = LightRig(light, np.full((1, 3), 0.3), np.zeros(3), environment=env)
    cams = front_camera(size=24)
    plain = Renderer(quad_scene(white_material(**base)), shader="lambert", lights=rig, device=device).render_numpy(cams)
    occ = Renderer(quad_scene(white_material(occlusion=np.full((4, 4), 0.25, np.float32), **base)), shader="lambert",
                   lights=rig, device=device).render_numpy(cams)
    on = plain[..., 3] == 1.0
    np.testing.assert_allclose(plain[on][:, :3], 0.3 + 0.5, atol=2e-3)
    np.testing.assert_allclose(occ[on][:, :3], 0.3 + 0.25 * 0.5, atol=2e-3)


def test_default_rig_lights_a_metal(device):
    """The default rig's studio environment lights a rough metal: with point lights and no
    environment most of it renders nearly black."""
    metal = white_material(metallic_factor=1.0, roughness_factor=0.3)
    metal.base_color_factor = np.array([0.9, 0.8, 0.6, 1.0], np.float32)
    cams = front_camera(size=32)
    lit = Renderer(sphere_scene(metal, 16, 32), device=device).render_numpy(cams)[0]
    old = Renderer(sphere_scene(metal, 16, 32), lights=default_light_rig(environment="none"),
                   device=device).render_numpy(cams)[0]
    on = lit[..., 3] == 1.0
    assert np.median(lit[on][:, :3].mean(1)) > 2.0 * np.median(old[on][:, :3].mean(1))


# --- host-side tables --------------------------------------------------------------------------

def test_sh9_projection_reproduces_low_frequency_irradiance():
    """For radiance a + b.d the irradiance / pi is exactly a + (2/3) b.n (bands 0 and 1)."""
    d, _ = equirect_directions(64, 128)
    b = np.array([0.2, -0.3, 0.1])
    radiance = 0.7 + d @ b
    coeffs = sh9_irradiance_coefficients(np.repeat(radiance[..., None], 3, 2))
    n = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, 0.8], [-0.48, 0.6, -0.64]])
    got = (sh9_basis(n) @ coeffs)[:, 0]
    np.testing.assert_allclose(got, 0.7 + (2 / 3) * (n @ b), atol=2e-3)


def test_prefilter_and_brdf_table():
    uniform = np.full((16, 32, 3), 0.8)
    np.testing.assert_allclose(prefilter_ggx(uniform, 0.6, 8, 16), 0.8, rtol=1e-9)
    table = split_sum_table()
    np.testing.assert_allclose(table[0].sum(-1), 1.0, atol=1e-3)  # a perfect mirror keeps all light
    assert np.all(table.sum(-1) <= 1.0 + 3e-2) and np.all(table >= 0)
    assert table[-1, -1].sum() < table[0, -1].sum()  # rough lobes lose energy to masking
    # a rougher level is a blurrier copy: its contrast drops
    env = Environment(direction_environment(64, 128))
    levels = env.tables()["levels"]
    assert [lv.std() for lv in levels[1:]] == sorted([lv.std() for lv in levels[1:]], reverse=True)


def test_environment_files(tmp_path):
    from warptex.imageio import write_exr

    img = direction_environment(16, 32) * 3.0
    (tmp_path / "env.hdr").write_bytes(encode_hdr(img))
    err = np.abs(read_hdr(tmp_path / "env.hdr") - img)
    assert np.all(err <= img.max(axis=2, keepdims=True) / 128)  # RGBE: 8 bits under a shared exponent
    write_exr(tmp_path / "env.exr", img)
    env = load_environment(str(tmp_path / "env.exr"), 2.0)
    np.testing.assert_allclose(env.radiance, img, rtol=1e-6)
    assert env.intensity == 2.0
    assert load_environment("none") is None and load_environment("studio").name == "studio"
    write_exr(tmp_path / "square.exr", np.ones((16, 16, 3), np.float32))
    write_exr(tmp_path / "negative.exr", -np.ones((16, 32, 3), np.float32))
    (tmp_path / "broken.hdr").write_bytes(encode_hdr(img)[:200])
    (tmp_path / "env.png").write_bytes(b"x")
    for name, problem in [("square.exr", "twice as wide"), ("negative.exr", "negative"), ("broken.hdr", "truncated|corrupt"),
                          ("env.png", ".exr or .hdr"), ("missing.hdr", "not found")]:
        with pytest.raises(WarptexError, match=problem) as info:
            load_environment(str(tmp_path / name))
        assert name in str(info.value)
    with pytest.raises(WarptexError, match="intensity"):
        load_environment("studio", -1.0)


def test_reference_sh_matches_host_basis(rng):
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    coeffs = rng.normal(size=(9, 3))
    np.testing.assert_allclose(ref.sh9_irradiance({"sh": coeffs}, n), np.maximum(sh9_basis(n) @ coeffs, 0), atol=1e-12)


# --- a normal-mapped glTF through load -> render -> export -> load -----------------------------

def write_normal_mapped_glb(path, tangent_angle_deg=30.0):
    """A quad GLB with base colour, normal, occlusion and emissive maps and a TANGENT attribute
    rotated in the quad's plane (so it differs from the tangents the UVs give)."""
    import trimesh
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    from warptex.tangents import LOADED_NAME, restore_tangent_name

    rng = np.random.default_rng(5)
    tn = np.stack([rng.uniform(0.3, 0.7, (16, 16)), rng.uniform(0.3, 0.7, (16, 16)), np.full((16, 16), 0.9)], -1)
    u8 = lambda a: Image.fromarray(np.rint(np.clip(a, 0, 1) * 255).astype(np.uint8))  # noqa: E731
    emissive = np.zeros((8, 8, 3))
    emissive[:2] = [0.8, 0.4, 0.1]
    material = PBRMaterial(baseColorTexture=u8(np.full((8, 8, 3), 0.6)), normalTexture=u8(tn),
                           occlusionTexture=u8(np.tile(np.linspace(0.3, 1, 8)[:, None, None], (1, 8, 3))),
                           emissiveTexture=u8(emissive), emissiveFactor=[1.0, 1.0, 1.0],
                           metallicFactor=0.0, roughnessFactor=0.6)
    a = np.radians(tangent_angle_deg)
    tangent = np.tile([np.cos(a), np.sin(a), 0.0, 1.0], (4, 1)).astype(np.float32)
    mesh = trimesh.Trimesh(
        vertices=[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]],
        vertex_normals=np.tile([0, 0, 1.0], (4, 1)), process=False,
        visual=TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]], material=material),
        vertex_attributes={LOADED_NAME: tangent})
    data = restore_tangent_name(trimesh.exchange.gltf.export_glb(trimesh.Scene(mesh), include_normals=True))
    path.write_bytes(data)
    return tangent


def glb_attributes(path):
    from warptex.tangents import _split_glb

    header, _ = _split_glb(path.read_bytes())
    return [set(p["attributes"]) for m in header["meshes"] for p in m["primitives"]], header


def test_normal_mapped_gltf_round_trip(tmp_path, device):
    from warptex.export import export_glb
    from warptex.scene import load_scene

    tangent = write_normal_mapped_glb(tmp_path / "in.glb")
    attrs, _ = glb_attributes(tmp_path / "in.glb")
    assert all("TANGENT" in a for a in attrs)
    scene = load_scene(tmp_path / "in.glb")
    np.testing.assert_allclose(scene.tangents.reshape(-1, 4), np.tile(tangent[0], (6, 1)), atol=1e-6)
    mat = scene.materials[0]
    assert mat.normal is not None and mat.occlusion is not None and mat.emissive is not None
    cams = front_camera(size=32)
    first = Renderer(scene, device=device).render_numpy(cams)
    # the file's tangents matter: the UV-derived frame (T = +x) shades the same map differently
    computed = load_scene(tmp_path / "in.glb")
    computed.tangents = compute_tangents(computed.positions, computed.triangles, computed.uvs, computed.normals)
    assert np.abs(Renderer(computed, device=device).render_numpy(cams) - first).max() > 1e-2

    export_glb(scene, tmp_path / "out.glb")
    attrs, header = glb_attributes(tmp_path / "out.glb")
    assert all("TANGENT" in a and "_TANGENT" not in a for a in attrs)
    accessor = header["accessors"][next(iter(header["meshes"]))["primitives"][0]["attributes"]["TANGENT"]]
    assert accessor["type"] == "VEC4" and accessor["componentType"] == 5126
    again = load_scene(tmp_path / "out.glb")
    np.testing.assert_allclose(again.tangents, scene.tangents, atol=1e-6)
    for name in ("normal", "occlusion", "emissive", "base_color"):
        np.testing.assert_array_equal(getattr(again.materials[0], name), getattr(mat, name))
    np.testing.assert_array_equal(again.materials[0].emissive_factor, mat.emissive_factor)
    np.testing.assert_allclose(Renderer(again, device=device).render_numpy(cams), first, atol=1e-6)


def test_emissive_is_optimizable_and_fixed_maps_are_not(device):
    """maps=("emissive",) moves the emissive map towards the targets' emission; normal and
    occlusion maps are not part of the optimizable textures."""
    from warptex.config import preset
    from warptex.optimize import optimize
    from warptex.textures import MAP_NAMES

    def quad(emissive_value):
        return quad_scene(white_material(base_color=np.full((8, 8, 3), 0.2, np.float32),
                                         emissive=np.full((8, 8, 3), emissive_value, np.float32),
                                         emissive_factor=np.ones(3, np.float32),
                                         normal=np.tile([0.5, 0.5, 1.0], (8, 8, 1)).astype(np.float32),
                                         occlusion=np.ones((8, 8), np.float32)))

    cams = front_camera(size=32)
    target = Renderer(quad(0.6), shader="unlit", device=device).render_numpy(cams)
    engine = Renderer(quad(0.2), shader="unlit", device=device)
    assert "normal" not in MAP_NAMES and "occlusion" not in MAP_NAMES
    assert set(engine.textures.names()) == {"base_color", "emissive"}
    # a constant rate (lr_decay 1): the default cosine decay would halve the 30 steps' travel
    config = preset("plain", steps=30, maps=("emissive",), texture_lr=2e-2, lr_decay=1.0)
    result = optimize(engine, cams, target[..., :3], target[..., 3], config=config)
    np.testing.assert_array_equal(result.textures["base_color"], engine.textures["base_color"])
    moved = result.textures["emissive"].mean()
    assert 0.35 < moved < 0.8, moved


def test_sphere_tangents_follow_u():
    """On a UV sphere (u = longitude) the tangents are d P / d u, (cos phi, 0, -sin phi), w = +1,
    away from the poles; corners shared by neighbouring triangles get one tangent."""
    scene = sphere_scene(white_material(normal=np.full((4, 4, 3), 0.5, np.float32)), rings=48, segments=96)
    t = compute_tangents(scene.positions, scene.triangles, scene.uvs, scene.normals)
    phi = scene.uvs[..., 0] * 2 * np.pi
    away = np.abs(scene.normals[..., 1]) < 0.8
    expect = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], -1)
    # within the facets: a corner averages chords half a segment (1.9 degrees) to either side
    assert np.degrees(np.arccos(np.clip(np.sum(t[..., :3] * expect, -1), -1, 1)))[away].max() < 2.0
    assert np.all(t[..., 3][away] == 1.0)


def test_loader_bakes_the_emissive_factor_and_export_keeps_the_file(tmp_path, device):
    """WaterBottle-style: a mostly black emissive map with a factor. Loading bakes the factor into
    the map (so rendering shows map * factor, not the factor); exporting an unchanged map writes
    the file's image and factor back; an optimized map is written with factor 1."""
    import trimesh
    from PIL import Image
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    from warptex.export import export_glb
    from warptex.scene import load_scene
    from warptex.textures import Textures

    glow = np.zeros((8, 8, 3), np.uint8)
    glow[:, :2] = 255
    mesh = trimesh.Trimesh(vertices=[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]],
                           process=False, visual=TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]], material=PBRMaterial(
                               baseColorTexture=Image.fromarray(np.full((8, 8, 3), 40, np.uint8)),
                               emissiveTexture=Image.fromarray(glow), emissiveFactor=[0.5, 0.5, 0.5])))
    (tmp_path / "bottle.glb").write_bytes(trimesh.exchange.gltf.export_glb(trimesh.Scene(mesh)))
    scene = load_scene(tmp_path / "bottle.glb")
    mat = scene.materials[0]
    np.testing.assert_array_equal(mat.emissive_factor, 1.0)
    assert mat.emissive.max() == 0.5 and (mat.emissive == 0).mean() == 0.75
    img = Renderer(scene, shader="unlit", device=device).render_numpy(front_camera(size=32))[0]
    on = img[..., 3] == 1.0
    assert np.median(img[on][:, 0]) < 0.05  # not the factor everywhere

    export_glb(scene, tmp_path / "same.glb")
    src = load_scene(tmp_path / "same.glb").materials[0].source_material
    np.testing.assert_allclose(src.emissiveFactor, 0.5)
    again = load_scene(tmp_path / "same.glb").materials[0]
    np.testing.assert_array_equal(again.emissive, mat.emissive)

    textures = Textures.from_scene(scene)
    textures["emissive"][:] = 0.25
    export_glb(scene, tmp_path / "new.glb", textures=textures)
    new = load_scene(tmp_path / "new.glb").materials[0]
    np.testing.assert_allclose(new.source_material.emissiveFactor, 1.0)
    np.testing.assert_allclose(new.emissive, 0.25, atol=0.5 / 255 + 1e-3)


def test_tangents_match_the_mikktspace_reference():
    """Against tangents that Morten Mikkelsen's reference mikktspace.c (genTangSpaceDefault, uv
    given with v up) computed for a bumpy 8 x 8 grid with noisy UVs whose left half is mirrored
    (tests/data/mikktspace_reference.npz; generated once with that C file, not part of warptex)."""
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "mikktspace_reference.npz")
    ours = compute_tangents(data["positions"], data["triangles"], data["uvs"], data["normals"])
    want = data["tangents"]
    np.testing.assert_array_equal(ours[..., 3], want[..., 3])
    assert (want[..., 3] < 0).any() and (want[..., 3] > 0).any()
    cos = np.sum(ours[..., :3] * want[..., :3], -1) / np.linalg.norm(want[..., :3], axis=-1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.1
