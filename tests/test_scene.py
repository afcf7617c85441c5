"""Scene loading (OBJ+MTL, GLB through trimesh), bad inputs, and the procedural default asset."""
import time

import numpy as np
import pytest
import trimesh
from PIL import Image

from warptex.errors import WarptexError
from warptex.imageio import srgb_to_linear
from warptex.procedural import GUTTER_SRGB, default_scene, island_rects, procedural_texture
from warptex.scene import load_scene

QUAD_OBJ = """mtllib quad.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 3 0 0
v 2 1 0
vt 0.25 0.75
vt 1 0.75
vt 1 1
vt 0.25 1
usemtl tex
f 1/1 2/2 3/3
f 1/1 3/3 4/4
usemtl plain
f 5 6 7
"""
QUAD_MTL = "newmtl tex\nKd 1 1 1\nmap_Kd quad.png\nnewmtl plain\nKd 0.2 0.4 0.6\n"


def write_obj(folder, obj=QUAD_OBJ, mtl=QUAD_MTL, texel=(128, 64, 255)):
    (folder / "quad.obj").write_text(obj)
    (folder / "quad.mtl").write_text(mtl)
    Image.fromarray(np.tile(np.array(texel, np.uint8), (4, 8, 1))).save(folder / "quad.png")
    return folder / "quad.obj"


def pbr(name, color=None, mr=None, **kw):
    return trimesh.visual.material.PBRMaterial(
        name=name,
        baseColorTexture=None if color is None else Image.fromarray(color),
        metallicRoughnessTexture=None if mr is None else Image.fromarray(mr),
        **kw,
    )


def write_multi_glb(path):
    """Two meshes, two materials, node transforms incl. a child node; returns the trimesh scene."""
    box = trimesh.creation.box()
    uv = np.linspace(0, 1, 16).reshape(8, 2)
    uv[0] = (0.1, 0.8)  # trimesh convention (v up)
    color = np.zeros((4, 6, 3), np.uint8)
    color[..., 0] = 128
    mr = np.zeros((4, 6, 3), np.uint8)
    mr[..., 0], mr[..., 1], mr[..., 2] = 200, 51, 255
    tex = pbr("tex", color, mr, baseColorFactor=[0.5, 1.0, 1.0, 1.0], metallicFactor=1.0, roughnessFactor=0.5)
    plain = pbr("plain", baseColorFactor=[0.2, 0.4, 0.6, 1.0], metallicFactor=0.0, roughnessFactor=0.7)
    a = trimesh.Trimesh(box.vertices, box.faces, visual=trimesh.visual.TextureVisuals(uv=uv, material=tex), process=False)
    b = trimesh.Trimesh(box.vertices * 0.5, box.faces, visual=trimesh.visual.TextureVisuals(material=plain), process=False)
    s = trimesh.Scene()
    s.add_geometry(a, node_name="A", geom_name="ga", transform=trimesh.transformations.translation_matrix([3, 0, 0]))
    rot = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    s.add_geometry(b, node_name="B", geom_name="gb", parent_node_name="A", transform=rot)
    s.export(path)
    return s


def mat_by_name(scene, name):
    return next(i for i, m in enumerate(scene.materials) if m.name == name)


def test_obj_mtl_png(tmp_path):
    scene = load_scene(write_obj(tmp_path))
    assert scene.triangles.shape == (3, 3) and scene.triangles.dtype == np.int32
    tex, plain = mat_by_name(scene, "tex"), mat_by_name(scene, "plain")
    assert sorted(scene.material_ids.tolist()) == sorted([tex, tex, plain])
    m = scene.materials[tex]
    assert m.base_color.shape == (4, 8, 3) and m.base_color.dtype == np.float32
    np.testing.assert_allclose(m.base_color[0, 0], srgb_to_linear(np.array([128, 64, 255]) / 255.0), atol=1e-6)
    np.testing.assert_allclose(scene.materials[plain].base_color_factor, [0.2, 0.4, 0.6, 1.0], atol=1 / 255)
    # the corner at position (0,0,0) has vt (0.25, 0.75): glTF convention flips v
    t = np.flatnonzero(scene.material_ids == tex)
    corners = scene.positions[scene.triangles[t]]
    hit = np.argwhere(np.all(np.abs(corners) < 1e-7, axis=2))[0]
    np.testing.assert_allclose(scene.uvs[t][tuple(hit)], [0.25, 0.25], atol=1e-6)
    assert scene.has_uv[t].all() and not scene.has_uv[scene.material_ids == plain].any()
    np.testing.assert_allclose(np.abs(scene.normals[..., 2]), 1.0, atol=1e-6)  # face normals of z=0 quads
    center, radius = scene.bounding_sphere()
    assert center.shape == (3,) and np.all(np.linalg.norm(scene.positions - center, axis=1) <= radius + 1e-6)


def test_glb_multi_mesh_node_transforms(tmp_path):
    write_multi_glb(tmp_path / "m.glb")
    scene = load_scene(tmp_path / "m.glb")
    assert scene.triangles.shape == (24, 3) and len(scene.materials) == 2
    tex, plain = mat_by_name(scene, "tex"), mat_by_name(scene, "plain")
    assert (scene.material_ids == tex).sum() == 12 and (scene.material_ids == plain).sum() == 12
    assert scene.has_uv[scene.material_ids == tex].all() and not scene.has_uv[scene.material_ids == plain].any()
    assert np.all(scene.uvs[scene.material_ids == plain] == 0)
    # A at x+3; B is A's child rotated 90 degrees about z: half-box around (3, 0, 0)
    ta = scene.positions[np.unique(scene.triangles[scene.material_ids == tex])]
    tb = scene.positions[np.unique(scene.triangles[scene.material_ids == plain])]
    np.testing.assert_allclose(ta.mean(axis=0), [3, 0, 0], atol=1e-6)
    np.testing.assert_allclose(np.sort(np.abs(tb - [3, 0, 0]), axis=0).max(axis=0), [0.25, 0.25, 0.25], atol=1e-6)
    # a known vertex's uv, converted to glTF convention
    t = np.flatnonzero(scene.material_ids == tex)
    corners = scene.positions[scene.triangles[t]]
    hit = np.argwhere(np.all(np.abs(corners - [2.5, -0.5, -0.5]) < 1e-6, axis=2))[0]
    np.testing.assert_allclose(scene.uvs[t][tuple(hit)], [0.1, 0.2], atol=1e-6)
    m = scene.materials[tex]
    # base color decoded from sRGB, its factor (0.5 on red) baked in; MR split into G and B
    np.testing.assert_allclose(m.base_color[..., 0], 0.5 * srgb_to_linear(np.float32(128 / 255)), atol=1e-3)
    np.testing.assert_allclose(m.roughness, 0.5 * 51 / 255, atol=1e-6)
    np.testing.assert_allclose(m.metallic, 1.0, atol=1e-6)
    np.testing.assert_allclose(m.metallic_roughness_r, 200 / 255, atol=1e-6)
    assert m.metallic_factor == 1.0 and m.roughness_factor == 1.0
    p = scene.materials[plain]
    assert p.base_color is None and p.roughness_factor == pytest.approx(0.7)
    assert set(scene.geometry_materials) == {"ga", "gb"} and scene.source is not None
    # normals are unit and agree with the outward winding
    c = scene.positions[scene.triangles]
    fn = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    assert np.all(np.einsum("tj,tcj->tc", fn, scene.normals) > 0)


def test_mirroring_transform_keeps_outward_winding(tmp_path):
    box = trimesh.creation.box()
    s = trimesh.Scene()
    s.add_geometry(box, node_name="M", geom_name="g", transform=np.diag([-1.0, 1, 1, 1]))
    s.export(tmp_path / "mirror.glb")
    scene = load_scene(tmp_path / "mirror.glb")
    c = scene.positions[scene.triangles]
    fn = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    assert np.all(np.einsum("tj,tj->t", fn, c.mean(axis=1)) > 0)


def test_missing_and_garbage_files(tmp_path):
    with pytest.raises(WarptexError, match="not found"):
        load_scene(tmp_path / "nope.glb")
    (tmp_path / "junk.glb").write_bytes(b"\x00\x01garbage" * 10)
    with pytest.raises(WarptexError, match="junk.glb"):
        load_scene(tmp_path / "junk.glb")
    (tmp_path / "junk.obj").write_text("this is not\nan obj file\n")
    with pytest.raises(WarptexError, match="junk.obj"):
        load_scene(tmp_path / "junk.obj")


def test_textured_mesh_without_uvs(tmp_path):
    obj = "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl tex\nf 1 2 3\n"
    with pytest.raises(WarptexError, match="no UV"):
        load_scene(write_obj(tmp_path, obj=obj))


def test_nan_vertex(tmp_path):
    obj = QUAD_OBJ.replace("v 1 1 0", "v nan 1 0")
    with pytest.raises(WarptexError, match="non-finite"):
        load_scene(write_obj(tmp_path, obj=obj))


def test_degenerate_triangle_dropped_with_warning(tmp_path):
    obj = QUAD_OBJ + "usemtl tex\nf 1/1 2/2 2/2\n"
    with pytest.warns(UserWarning, match="degenerate"):
        scene = load_scene(write_obj(tmp_path, obj=obj))
    assert len(scene.triangles) == 3


def test_large_texture_downscaled_with_warning(tmp_path):
    path = write_obj(tmp_path)
    with pytest.warns(UserWarning, match="downscaled"):
        scene = load_scene(path, max_texture_size=4)
    m = scene.materials[mat_by_name(scene, "tex")]
    assert m.base_color.shape == (2, 4, 3) and m.original_sizes["base_color"] == (4, 8)


def test_default_scene():
    t0 = time.perf_counter()
    scene = default_scene()
    assert time.perf_counter() - t0 < 2.0  # budget is 0.5 s; slack for loaded CI machines
    box = scene.material_ids == 0
    assert 2000 <= box.sum() <= 5000 and len(scene.materials) == 2
    assert scene.has_uv[box].all() and not scene.has_uv[~box].any()
    uv = scene.uvs[box]
    assert uv.min() >= 0 and uv.max() <= 1
    m = scene.materials[0]
    size = m.base_color.shape[0]
    assert m.base_color.shape == (256, 256, 3) and m.roughness.shape == m.metallic.shape == (256, 256)
    # every corner lies inside one of the islands, and the gutter outside holds the neutral colour
    rects = np.array(island_rects(size), float) / size
    eps = 1e-6
    inside = [
        (uv[..., 0] >= x0 - eps) & (uv[..., 0] <= x0 + s + eps) & (uv[..., 1] >= y0 - eps) & (uv[..., 1] <= y0 + s + eps)
        for x0, y0, s in rects
    ]
    assert np.all(np.any(inside, axis=0).all(axis=1))
    gutter = np.ones((size, size), bool)
    for x0, y0, s in island_rects(size):
        gutter[y0 : y0 + s, x0 : x0 + s] = False
    np.testing.assert_allclose(m.base_color[gutter], srgb_to_linear(np.float32(GUTTER_SRGB)), atol=1e-6)
    # rich detail: strong variation and strong texel-to-texel gradients inside the islands
    isl = ~gutter
    assert m.base_color[isl].std() > 0.15
    grad = np.abs(np.diff(m.base_color, axis=1)).mean()
    assert grad > 0.03
    assert 0.005 < (m.metallic > 0.5).mean() < 0.3 and m.roughness[isl].std() > 0.05
    # outward winding consistent with shading normals, unit normals
    c = scene.positions[scene.triangles]
    fn = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    assert np.all(np.einsum("tj,tcj->tc", fn, scene.normals) > 0)
    np.testing.assert_allclose(np.linalg.norm(scene.normals, axis=2), 1.0, atol=1e-5)


def test_default_scene_deterministic_and_sizes():
    a, b = procedural_texture(128, seed=3), procedural_texture(128, seed=3)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(procedural_texture(128, seed=4)["base_color"], a["base_color"])
    s = default_scene(texture_size=512, stand=False)
    assert len(s.materials) == 1 and s.materials[0].base_color.shape == (512, 512, 3)
    with pytest.raises(WarptexError):
        default_scene(texture_size=8)


def test_missing_texture_files(tmp_path):
    path = write_obj(tmp_path)
    (tmp_path / "quad.png").unlink()
    # an OBJ whose texture is missing would load untextured (trimesh: a 2x2 placeholder), so it is
    # an error naming the MTL and the texture, as for glTF
    with pytest.raises(WarptexError, match="quad.png") as e:
        load_scene(path)
    assert e.value.path.endswith("quad.mtl")
    (tmp_path / "m.gltf").write_text('{"asset": {"version": "2.0"}, "images": [{"uri": "gone.png"}]}')
    with pytest.raises(WarptexError, match="gone.png"):
        load_scene(tmp_path / "m.gltf")
