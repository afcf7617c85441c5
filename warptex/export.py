"""Write a scene back as a GLB: the original geometry, UVs, nodes and materials, with the
optimized base color / metallic-roughness maps embedded at their original resolution.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import WarptexError
from .imageio import atomic_write, linear_to_srgb
from .scene import Scene, resize_map
from .tangents import LOADED_NAME, restore_tangent_name
from .textures import MAP_NAMES, Textures


def _to_uint8(a: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(a, 0.0, 1.0) * 255.0).astype(np.uint8)


def _pil(a: np.ndarray):
    from PIL import Image

    return Image.fromarray(np.ascontiguousarray(a))


def _final_maps(scene: Scene, textures: Textures | None, path) -> list[dict]:
    """Per material {map name: array or None}: from `textures` where it has the map, else the scene."""
    out = []
    for m, mat in enumerate(scene.materials):
        maps = {}
        for name in MAP_NAMES:
            img = None
            if textures is not None and name in textures and textures.layouts[name].has(m):
                img = textures.image(name, m)
            if img is None:
                img = getattr(mat, name)
            elif img.ndim == 3 and img.shape[2] == 1:
                img = img[:, :, 0]
            if img is not None and not np.all(np.isfinite(img)):
                raise WarptexError(f"{name} map of material {mat.name!r} contains NaN or infinite values", path)
            maps[name] = None if img is None else np.asarray(img, np.float32)
        out.append(maps)
    return out


def _pbr_material(mat, maps: dict, path):
    """trimesh PBRMaterial for one Material with its final maps (factors are baked, so 1)."""
    from trimesh.visual.material import PBRMaterial

    src = mat.source_material if isinstance(mat.source_material, PBRMaterial) else None
    kw = dict(
        name=mat.name,
        baseColorFactor=np.asarray(mat.base_color_factor, np.float64).reshape(4),
        metallicFactor=float(mat.metallic_factor),
        roughnessFactor=float(mat.roughness_factor),
        emissiveFactor=np.asarray(mat.emissive_factor, np.float64).reshape(3),
        alphaMode=mat.alpha_mode,
        alphaCutoff=mat.alpha_cutoff,
        doubleSided=bool(mat.double_sided),
    )
    color = maps["base_color"]
    if color is not None:
        if "base_color" in mat.original_sizes:
            color = resize_map(color, *mat.original_sizes["base_color"])
        srgb = _to_uint8(linear_to_srgb(color))
        alpha = mat.base_color_alpha
        if alpha is not None:
            srgb = np.concatenate([srgb, _to_uint8(resize_map(alpha, *srgb.shape[:2]))[:, :, None]], axis=2)
        kw["baseColorTexture"] = _pil(srgb)

    rough, metal = maps["roughness"], maps["metallic"]
    mr_image = None
    if rough is not None or metal is not None:
        h, w = (rough if rough is not None else metal).shape[:2]
        if "metallic_roughness" in mat.original_sizes:
            h, w = mat.original_sizes["metallic_roughness"]
        # a missing channel keeps its factor's value, so both factors can become 1
        g = np.full((h, w), mat.roughness_factor, np.float32) if rough is None else resize_map(rough, h, w)
        b = np.full((h, w), mat.metallic_factor, np.float32) if metal is None else resize_map(metal, h, w)
        r = np.ones((h, w), np.float32) if mat.metallic_roughness_r is None else resize_map(mat.metallic_roughness_r, h, w)
        mr_image = _pil(_to_uint8(np.stack([r, g, b], axis=2)))
        kw["metallicRoughnessTexture"] = mr_image
        kw["metallicFactor"] = kw["roughnessFactor"] = 1.0

    # maps warptex never changes: the original images when there are some (no re-encoding loss)
    if src is not None and src.normalTexture is not None:
        kw["normalTexture"] = src.normalTexture
    elif mat.normal is not None:
        kw["normalTexture"] = _pil(_to_uint8(mat.normal))
    if src is not None and src.occlusionTexture is not None:
        packed = src.occlusionTexture is src.metallicRoughnessTexture and mr_image is not None
        kw["occlusionTexture"] = mr_image if packed else src.occlusionTexture
    elif mat.occlusion is not None:
        kw["occlusionTexture"] = _pil(_to_uint8(mat.occlusion))
    # emissive: the file's image and factor while the map is unchanged (the loader baked the
    # factor into the map), else the new map with factor 1
    emissive = maps.get("emissive")
    unchanged = emissive is None or (mat.emissive is not None and np.array_equal(emissive, mat.emissive))
    if src is not None and src.emissiveTexture is not None and unchanged:
        kw["emissiveTexture"] = src.emissiveTexture
        if src.emissiveFactor is not None:
            kw["emissiveFactor"] = np.asarray(src.emissiveFactor, np.float64).reshape(3)
    elif emissive is not None:
        if "emissive" in mat.original_sizes:
            emissive = resize_map(emissive, *mat.original_sizes["emissive"])
        kw["emissiveTexture"] = _pil(_to_uint8(linear_to_srgb(emissive)))
        kw["emissiveFactor"] = np.ones(3)
    return PBRMaterial(**kw)


def _from_source(scene: Scene, pbrs: list):
    """The loaded trimesh scene with every textured geometry's material replaced (graph kept)."""
    import trimesh
    from trimesh.visual import TextureVisuals

    src = scene.source
    geometry = {}
    for gname, geom in src.geometry.items():
        mid = scene.geometry_materials.get(gname)
        if mid is None or not isinstance(geom, trimesh.Trimesh) or not isinstance(geom.visual, TextureVisuals):
            geometry[gname] = geom.copy()
            continue
        kw = {}
        if "vertex_normals" in geom._cache.cache:
            kw["vertex_normals"] = geom._cache.cache["vertex_normals"]
        tangents = getattr(geom, "vertex_attributes", {}).get(LOADED_NAME)
        if tangents is not None:  # the file's TANGENT, written back under its glTF name below
            kw["vertex_attributes"] = {LOADED_NAME: np.asarray(tangents, np.float32).copy()}
        uv = geom.visual.uv
        new = trimesh.Trimesh(
            vertices=geom.vertices.copy(),
            faces=geom.faces.copy(),
            visual=TextureVisuals(uv=None if uv is None else np.array(uv), material=pbrs[mid]),
            process=False,
            **kw,
        )
        new.metadata.update(geom.metadata)
        geometry[gname] = new
    return trimesh.Scene(geometry=geometry, graph=src.graph.copy(), metadata=dict(src.metadata))


def _from_arrays(scene: Scene, pbrs: list):
    """A trimesh scene with one mesh per material, corners merged where position, uv and normal agree."""
    import trimesh
    from trimesh.visual import TextureVisuals

    out = trimesh.Scene()
    used_names = set()
    for m, mat in enumerate(scene.materials):
        idx = np.flatnonzero(scene.material_ids == m)
        if len(idx) == 0:
            continue
        tris = scene.triangles[idx]
        pos = scene.positions[tris].reshape(-1, 3)
        uv = scene.uvs[idx].reshape(-1, 2).copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # trimesh (and its exporter) expect v up
        nrm = scene.normals[idx].reshape(-1, 3)
        with_uv = bool(scene.has_uv[idx].any())
        key = np.concatenate([pos, uv, nrm] if with_uv else [pos, nrm], axis=1).astype(np.float32)
        rows, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
        mesh = trimesh.Trimesh(
            vertices=pos[first].astype(np.float64),
            faces=inverse.reshape(-1, 3),
            vertex_normals=nrm[first].astype(np.float64),
            visual=TextureVisuals(uv=uv[first] if with_uv else None, material=pbrs[m]),
            process=False,
        )
        name = mat.name or f"material_{m}"
        while name in used_names:
            name += "_"
        used_names.add(name)
        out.add_geometry(mesh, geom_name=name, node_name=name)
    return out


def export_glb(scene: Scene, path: str | os.PathLike, textures: Textures | None = None) -> None:
    """Write `scene` as a binary glTF at `path`, atomically.

    Geometry, UVs, glTF tangents, node graph, materials and every map warptex does not optimize
    (normal, occlusion, base color alpha; emissive unless optimized) come from the loaded asset;
    base color and emissive (sRGB 8-bit PNG) and metallic-roughness (G = roughness, B = metallic, R kept, e.g. packed occlusion) come from
    `textures` where it has them, else from the scene's materials, at the file's original
    resolution. Procedural scenes (`scene.source is None`) are built from the scene's arrays.
    """
    import trimesh

    if textures is not None:
        for name, lay in textures.layouts.items():
            if len(lay.offsets) != len(scene.materials):
                raise WarptexError(
                    f"textures have {len(lay.offsets)} materials for {name}, the scene has {len(scene.materials)}", path
                )
    maps = _final_maps(scene, textures, path)
    pbrs = [_pbr_material(mat, maps[m], path) for m, mat in enumerate(scene.materials)]
    if scene.source is not None:
        tm_scene = _from_source(scene, pbrs)
        include_normals = None  # exactly the meshes whose file had normals
    else:
        tm_scene = _from_arrays(scene, pbrs)
        include_normals = True
    data = restore_tangent_name(trimesh.exchange.gltf.export_glb(tm_scene, include_normals=include_normals))

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(data)

    atomic_write(path, write)
