"""GLB export round trips: geometry, UVs, nodes, kept maps and the optimized maps."""
import numpy as np
import pytest
import trimesh
from PIL import Image

from test_scene import mat_by_name, write_multi_glb, write_obj
from warptex.errors import WarptexError
from warptex.export import export_glb
from warptex.imageio import linear_to_srgb
from warptex.procedural import default_scene
from warptex.scene import load_scene
from warptex.textures import Textures

Q8 = 0.5 / 255 + 1e-6  # half an 8-bit code value


def corner_table(scene, material):
    """Sorted rows (x, y, z, u, v) of every corner of the material's triangles."""
    t = np.flatnonzero(scene.material_ids == material)
    rows = np.concatenate([scene.positions[scene.triangles[t]], scene.uvs[t]], axis=2).reshape(-1, 5)
    return rows[np.lexsort(np.round(rows, 4).T[::-1])]


def assert_same_geometry(a, b):
    pa = np.unique(np.round(a.positions, 5), axis=0)
    pb = np.unique(np.round(b.positions, 5), axis=0)
    np.testing.assert_allclose(pa, pb, atol=1e-5)
    assert len(a.triangles) == len(b.triangles)
    for m, mat in enumerate(a.materials):
        np.testing.assert_allclose(corner_table(a, m), corner_table(b, mat_by_name(b, mat.name)), atol=1e-5)


def assert_maps_close(ma, mb):
    np.testing.assert_allclose(linear_to_srgb(mb.base_color), linear_to_srgb(ma.base_color), atol=Q8)
    np.testing.assert_allclose(mb.roughness, ma.roughness, atol=Q8)
    np.testing.assert_allclose(mb.metallic, ma.metallic, atol=Q8)


def test_procedural_round_trip(tmp_path):
    scene = default_scene(texture_size=128)
    export_glb(scene, tmp_path / "p.glb")
    back = load_scene(tmp_path / "p.glb")
    assert_same_geometry(scene, back)
    b = mat_by_name(back, "procedural")
    assert_maps_close(scene.materials[0], back.materials[b])
    assert back.has_uv[back.material_ids == b].all()
    stand = back.materials[mat_by_name(back, "stand")]
    assert stand.base_color is None and stand.roughness_factor == pytest.approx(0.7)
    assert [p.name for p in tmp_path.iterdir()] == ["p.glb"]


def test_glb_round_trip_with_optimized_maps(tmp_path):
    write_multi_glb(tmp_path / "m.glb")
    scene = load_scene(tmp_path / "m.glb")
    tex = Textures.from_scene(scene)
    rng = np.random.default_rng(0)
    for name in tex.names():
        tex[name][:] = rng.random(tex[name].shape).astype(np.float32)
    export_glb(scene, tmp_path / "out.glb", tex)
    back = load_scene(tmp_path / "out.glb")
    assert_same_geometry(scene, back)
    t = mat_by_name(scene, "tex")
    mb = back.materials[mat_by_name(back, "tex")]
    np.testing.assert_allclose(linear_to_srgb(mb.base_color), linear_to_srgb(tex.image("base_color", t)), atol=Q8)
    np.testing.assert_allclose(mb.roughness, tex.image("roughness", t), atol=Q8)
    np.testing.assert_allclose(mb.metallic, tex.image("metallic", t), atol=Q8)
    # the R channel of the packed texture survives; node structure survives
    np.testing.assert_allclose(mb.metallic_roughness_r, 200 / 255, atol=Q8)
    graph = back.source.graph
    assert set(graph.nodes_geometry) == {"A", "B"} and graph.transforms.parents["B"] == "A"
    # the scene itself was not modified by exporting
    assert scene.materials[t].base_color[..., 1].max() == 0


def test_kept_maps_and_packed_occlusion(tmp_path):
    box = trimesh.creation.box()
    uv = np.random.default_rng(1).random((8, 2))
    orm = np.zeros((4, 4, 3), np.uint8)
    orm[..., 0], orm[..., 1], orm[..., 2] = 90, 160, 30
    orm_img = Image.fromarray(orm)
    normal = Image.fromarray(np.full((2, 2, 3), (128, 128, 255), np.uint8))
    mat = trimesh.visual.material.PBRMaterial(
        name="orm",
        baseColorTexture=Image.fromarray(np.full((4, 4, 4), 180, np.uint8)),
        metallicRoughnessTexture=orm_img,
        occlusionTexture=orm_img,
        normalTexture=normal,
        alphaMode="MASK",
        alphaCutoff=0.3,
        doubleSided=True,
    )
    visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
    trimesh.Scene(trimesh.Trimesh(box.vertices, box.faces, visual=visual, process=False)).export(tmp_path / "orm.glb")
    scene = load_scene(tmp_path / "orm.glb")
    tex = Textures.from_scene(scene)
    tex["roughness"][:] = 0.25
    export_glb(scene, tmp_path / "out.glb", tex)
    m = load_scene(tmp_path / "out.glb").materials[0]
    np.testing.assert_allclose(m.roughness, 0.25, atol=Q8)
    np.testing.assert_allclose(m.metallic, 30 / 255, atol=Q8)
    np.testing.assert_allclose(m.occlusion, 90 / 255, atol=Q8)
    np.testing.assert_allclose(m.normal, np.broadcast_to(np.array([128, 128, 255]) / 255, m.normal.shape), atol=1e-6)
    np.testing.assert_allclose(m.base_color_alpha, 180 / 255, atol=1e-6)
    assert m.alpha_mode == "MASK" and m.alpha_cutoff == pytest.approx(0.3) and m.double_sided


def test_obj_source_round_trip_and_original_resolution(tmp_path):
    path = write_obj(tmp_path)
    with pytest.warns(UserWarning, match="downscaled"):
        scene = load_scene(path, max_texture_size=4)
    export_glb(scene, tmp_path / "o.glb")
    back = load_scene(tmp_path / "o.glb")
    assert_same_geometry(scene, back)
    m = back.materials[mat_by_name(back, "tex")]
    assert m.base_color.shape == (4, 8, 3)  # scaled back to the file's resolution
    expected = scene.materials[mat_by_name(scene, "tex")].base_color.mean((0, 1))
    np.testing.assert_allclose(m.base_color, np.broadcast_to(expected, m.base_color.shape), atol=0.01)


def test_export_errors_leave_no_file(tmp_path):
    scene = default_scene(texture_size=64)
    tex = Textures.from_scene(scene)
    tex["base_color"][5] = np.nan
    with pytest.raises(WarptexError, match="NaN"):
        export_glb(scene, tmp_path / "bad.glb", tex)
    with pytest.raises(WarptexError, match="does not exist"):
        export_glb(scene, tmp_path / "missing" / "x.glb")
    assert list(tmp_path.iterdir()) == []
