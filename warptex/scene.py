"""The asset being textured: one world-space triangle list with per-triangle materials, and loaders.

`load_scene` reads OBJ+MTL, glTF and GLB through trimesh; see docs/architecture.md for the contract.
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .asset_files import check_asset_files
from .errors import WarptexError
from .imageio import srgb_to_linear

MAX_TEXTURE_SIZE = 4096
# Asset scale that float32 positions render correctly (see load_scene).
MIN_EXTENT = 1e-6
MAX_COORDINATE = 1e7


@dataclass
class Material:
    """One glTF-style metallic-roughness material.

    Where a map is present its glTF factor has been multiplied into it at load time and the
    factor set to 1 (alpha factor excepted), so map values are the final shading values whether
    or not a consumer multiplies by the factor.
    """

    name: str = "material"
    base_color_factor: np.ndarray = field(default_factory=lambda: np.ones(4, np.float32))  # [4] linear RGBA
    metallic_factor: float = 0.0
    roughness_factor: float = 0.5
    emissive_factor: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))  # [3] linear
    base_color: np.ndarray | None = None  # [Ht, Wt, 3] float32 linear (decoded from sRGB)
    roughness: np.ndarray | None = None  # [Ht, Wt] float32 (metallicRoughness G)
    metallic: np.ndarray | None = None  # [Ht, Wt] float32 (metallicRoughness B)
    normal: np.ndarray | None = None  # [Hn, Wn, 3] float32 0..1 as stored (tangent-space), shaded, never optimized
    occlusion: np.ndarray | None = None  # [Ho, Wo] float32 (R channel), shaded, never optimized
    emissive: np.ndarray | None = None  # [He, We, 3] float32 linear, emissive factor baked in (factor then 1)
    # --- kept so that the exporter can write the asset back faithfully
    base_color_alpha: np.ndarray | None = None  # [Ht, Wt] float32 alpha of the base color texture
    metallic_roughness_r: np.ndarray | None = None  # [Ht, Wt] R of the packed texture (often occlusion)
    original_sizes: dict = field(default_factory=dict)  # map name -> (H, W) in the file, if downscaled
    alpha_mode: str | None = None  # glTF "OPAQUE" | "MASK" | "BLEND"
    alpha_cutoff: float | None = None
    double_sided: bool = False
    source_material: object | None = None  # the trimesh material it came from (original images)

    def has_maps(self) -> bool:
        """True when the material has at least one map (optimizable or not): its parts need UVs."""
        return any(m is not None for m in (self.base_color, self.roughness, self.metallic, self.emissive,
                                           self.normal, self.occlusion))

    def __repr__(self) -> str:
        # Short on purpose: the dataclass default prints every texel of every map.
        maps = [f"{n} {a.shape[1]}x{a.shape[0]}" for n in ("base_color", "roughness", "metallic", "normal",
                                                           "occlusion", "emissive")
                if (a := getattr(self, n)) is not None]
        return f"Material({self.name!r}, " + (", ".join(maps) if maps else "factors only") + ")"


@dataclass
class Scene:
    """World-space triangle soup of an asset (all node transforms applied)."""

    positions: np.ndarray  # [N, 3] float32 world-space vertices
    triangles: np.ndarray  # [T, 3] int32 into positions
    uvs: np.ndarray  # [T, 3, 2] float32 per-corner uv, glTF convention; 0 where has_uv is False
    normals: np.ndarray  # [T, 3, 3] float32 per-corner unit shading normals
    material_ids: np.ndarray  # [T] int32 into materials
    has_uv: np.ndarray  # [T] bool: the triangle has UVs and its material has maps
    materials: list[Material]
    source: object | None = None  # the loaded trimesh.Scene, None for procedural scenes
    path: str | None = None
    # trimesh geometry name -> index into materials (what the exporter rewrites)
    geometry_materials: dict = field(default_factory=dict)
    # [T, 3, 4] float32 per-corner tangents (xyz unit, w = bitangent sign, glTF) for triangles of
    # normal-mapped materials (the file's TANGENT, else computed from the UVs); zeros elsewhere.
    # None: no material has a normal map (or not computed yet: `ensure_tangents`).
    tangents: np.ndarray | None = None

    def needs_tangents(self) -> np.ndarray:
        """[T] bool: triangles with UVs whose material has a normal map."""
        mapped = np.array([m.normal is not None for m in self.materials], bool)
        return mapped[self.material_ids] & np.asarray(self.has_uv, bool) if len(mapped) else np.zeros(0, bool)

    def ensure_tangents(self) -> np.ndarray | None:
        """The per-corner tangents, computed from the UVs (warptex.tangents) where the scene has a
        normal-mapped triangle and none were loaded; None when no triangle needs them."""
        need = self.needs_tangents()
        if not need.any():
            return self.tangents
        if self.tangents is None:
            from .tangents import compute_tangents

            self.tangents = compute_tangents(self.positions, self.triangles, self.uvs, self.normals, need)
        return self.tangents

    @property
    def triangle_count(self) -> int:
        return int(len(self.triangles))

    def __repr__(self) -> str:
        # Short on purpose: the dataclass default prints every vertex and texel.
        where = self.path if self.path else "procedural"
        mats = ", ".join(repr(m) for m in self.materials)
        return (f"Scene({where!r}, {len(self.positions)} vertices, {self.triangle_count} triangles, "
                f"{len(self.materials)} material{'s' if len(self.materials) != 1 else ''}: [{mats}])")

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """(center float32 [3], radius float) enclosing every vertex used by a triangle."""
        used = self.positions[np.unique(self.triangles)] if len(self.triangles) else self.positions
        lo, hi = used.min(axis=0), used.max(axis=0)
        center = ((lo + hi) * 0.5).astype(np.float32)
        radius = float(np.sqrt(((used - center) ** 2).sum(axis=1)).max())
        return center, max(radius, 1e-8)


# ----------------------------------------------------------------------------- textures from trimesh
def _image_array(img) -> np.ndarray:
    from .imageio import _pil_to_array

    return _pil_to_array(img)


def _limit_size(a: np.ndarray, what: str, path, max_size: int) -> tuple[np.ndarray, tuple[int, int] | None]:
    """Downscale a map larger than max_size (warning); returns (map, original (H, W) or None)."""
    h, w = a.shape[:2]
    if max(h, w) <= max_size:
        return a, None
    s = max_size / max(h, w)
    nh, nw = max(1, round(h * s)), max(1, round(w * s))
    warnings.warn(
        f"{path}: {what} texture is {w}x{h}, larger than {max_size}; downscaled to {nw}x{nh} for "
        f"optimization (export scales it back to {w}x{h})",
        stacklevel=3,
    )
    return resize_map(a, nh, nw), (h, w)


def _base_color_map(img, path, max_size: int) -> tuple[np.ndarray, np.ndarray | None, tuple[int, int] | None]:
    """(linear colour [H, W, 3], alpha [H, W] or None, original (H, W) when downscaled) of a base
    colour texture, as `_limit_size(srgb_to_linear(...))` computes it.

    An 8-bit image is decoded through a 256-entry table, and one larger than max_size by a whole
    factor is box-reduced in strips of rows as it is decoded, so an 8192^2 texture never exists
    as float32 whole (it took 3.7 GB and 51 s on the 2-core CPU; the float pipeline is the fallback
    for other sizes and modes)."""
    a = np.asarray(img) if getattr(img, "mode", None) in ("L", "LA", "RGB", "RGBA") else None
    if a is None or a.dtype != np.uint8:
        color, alpha = _rgb(_image_array(img))
        color, orig = _limit_size(srgb_to_linear(color), "base color", path, max_size)
        return color, None if alpha is None else resize_map(alpha, *color.shape[:2]), orig
    a = a[:, :, None] if a.ndim == 2 else a
    h, w, c = a.shape
    k = -(-max(h, w) // max_size)  # the whole reduction factor that fits max_size
    if k > 1 and (h % k or w % k):
        color, alpha = _rgb(_image_array(img))
        color, orig = _limit_size(srgb_to_linear(color), "base color", path, max_size)
        return color, None if alpha is None else resize_map(alpha, *color.shape[:2]), orig
    color_channels = c if c in (1, 3) else c - 1
    srgb_table = srgb_to_linear(np.arange(256, dtype=np.float32) / 255.0)
    alpha_table = np.arange(256, dtype=np.float32) / 255.0
    out = np.empty((h // k, w // k, c), np.float32)
    rows = k * max(1, 256 // k)
    for y in range(0, h, rows):
        strip = a[y:y + rows]
        block = np.empty(strip.shape, np.float32)
        block[..., :color_channels] = srgb_table[strip[..., :color_channels]]
        block[..., color_channels:] = alpha_table[strip[..., color_channels:]]
        if k > 1:
            # sum the k columns, then the k rows, of each block: contiguous passes
            block = block.reshape(-1, w // k, k, c).sum(axis=2).reshape(-1, k, w // k, c).sum(axis=1) / (k * k)
        out[y // k:(y + rows) // k] = block
    if k > 1:
        warnings.warn(f"{path}: base color texture is {w}x{h}, larger than {max_size}; downscaled to "
                      f"{w // k}x{h // k} for optimization (export scales it back to {w}x{h})", stacklevel=4)
    color, alpha = _rgb(out)
    return color, alpha, (h, w) if k > 1 else None


def resize_map(a: np.ndarray, height: int, width: int) -> np.ndarray:
    """Resize a float32 map [H, W] or [H, W, C] (box filter down, bilinear up)."""
    from PIL import Image

    if a.shape[:2] == (height, width):
        return a
    down = height * width < a.shape[0] * a.shape[1]
    method = Image.Resampling.BOX if down else Image.Resampling.BILINEAR
    chans = [a] if a.ndim == 2 else [a[:, :, c] for c in range(a.shape[2])]
    out = [
        np.asarray(Image.fromarray(np.ascontiguousarray(c, np.float32)).resize((width, height), method), np.float32)
        for c in chans
    ]
    return out[0] if a.ndim == 2 else np.stack(out, axis=2)


def _rgb(a: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """[H, W, C] as stored -> (colour [H, W, 3], alpha [H, W] or None)."""
    c = a.shape[2]
    color = np.repeat(a[:, :, :1], 3, axis=2) if c in (1, 2) else a[:, :, :3]
    alpha = a[:, :, c - 1] if c in (2, 4) else None
    return np.ascontiguousarray(color, np.float32), None if alpha is None else np.ascontiguousarray(alpha)


def _factor(value, default: float) -> float:
    return default if value is None else float(value)


def _convert_material(mat, name: str, path, max_size: int) -> Material:
    """trimesh PBRMaterial / SimpleMaterial (or None) -> Material with factors baked into maps."""
    from trimesh.visual import material as tm

    out = Material(name=name, source_material=mat, metallic_factor=0.0, roughness_factor=1.0)
    if isinstance(mat, tm.PBRMaterial):
        bcf = np.ones(4, np.float32)
        if mat.baseColorFactor is not None:
            bcf = np.asarray(mat.baseColorFactor, np.float32).reshape(4) / 255.0
        metallic_factor = _factor(mat.metallicFactor, 1.0)  # glTF defaults
        roughness_factor = _factor(mat.roughnessFactor, 1.0)
        out.base_color_factor = bcf
        out.metallic_factor, out.roughness_factor = metallic_factor, roughness_factor
        if mat.baseColorTexture is not None:
            color, alpha, orig = _base_color_map(mat.baseColorTexture, path, max_size)
            out.base_color = (color * bcf[:3]).astype(np.float32)
            out.base_color_factor = np.array([1, 1, 1, bcf[3]], np.float32)
            out.base_color_alpha = None if alpha is None else resize_map(alpha, *color.shape[:2])
            if orig:
                out.original_sizes["base_color"] = orig
        if mat.metallicRoughnessTexture is not None:
            mr = _image_array(mat.metallicRoughnessTexture)
            mr = np.repeat(mr[:, :, :1], 3, axis=2) if mr.shape[2] < 3 else mr[:, :, :3]
            mr, orig = _limit_size(np.ascontiguousarray(mr), "metallic-roughness", path, max_size)
            out.roughness = np.ascontiguousarray(mr[:, :, 1] * roughness_factor, np.float32)
            out.metallic = np.ascontiguousarray(mr[:, :, 2] * metallic_factor, np.float32)
            out.metallic_roughness_r = np.ascontiguousarray(mr[:, :, 0], np.float32)
            out.metallic_factor = out.roughness_factor = 1.0
            if orig:
                out.original_sizes["metallic_roughness"] = orig
        if mat.normalTexture is not None:
            out.normal, _ = _limit_size(_rgb(_image_array(mat.normalTexture))[0], "normal", path, max_size)
        if mat.occlusionTexture is not None:
            occlusion = np.ascontiguousarray(_image_array(mat.occlusionTexture)[:, :, 0])
            out.occlusion, _ = _limit_size(occlusion, "occlusion", path, max_size)
        if mat.emissiveFactor is not None:
            out.emissive_factor = np.asarray(mat.emissiveFactor, np.float32).reshape(3)
        if mat.emissiveTexture is not None:
            # glTF: emission = texture * factor. The factor is baked in like the other maps', so
            # a mostly black map with factor [1, 1, 1] (Khronos' WaterBottle) stays mostly black.
            emissive, orig = _limit_size(srgb_to_linear(_rgb(_image_array(mat.emissiveTexture))[0]), "emissive",
                                         path, max_size)
            out.emissive = np.ascontiguousarray(emissive * out.emissive_factor, np.float32)
            out.emissive_factor = np.ones(3, np.float32)
            if orig:
                out.original_sizes["emissive"] = orig
        out.alpha_mode = mat.alphaMode
        out.alpha_cutoff = None if mat.alphaCutoff is None else float(mat.alphaCutoff)
        out.double_sided = bool(mat.doubleSided)
    elif isinstance(mat, tm.SimpleMaterial):
        # MTL carries no metalness; the specular exponent maps to roughness as trimesh's to_pbr does
        out.roughness_factor = float((2.0 / (mat.glossiness + 2.0)) ** 0.25)
        diffuse = np.asarray(mat.diffuse, np.float32).reshape(4) / 255.0
        if mat.image is not None:
            # OBJ viewers show map_Kd unmodulated; trimesh invents a 0.4 grey Kd when the MTL has
            # none, so multiplying would darken most assets
            color, alpha, orig = _base_color_map(mat.image, path, max_size)
            out.base_color = color
            out.base_color_factor = np.array([1, 1, 1, diffuse[3]], np.float32)
            out.base_color_alpha = None if alpha is None else resize_map(alpha, *color.shape[:2])
            if orig:
                out.original_sizes["base_color"] = orig
        else:
            out.base_color_factor = diffuse
    elif mat is not None and hasattr(mat, "main_color"):
        out.base_color_factor = np.asarray(mat.main_color, np.float32).reshape(4) / 255.0
    return out


# ----------------------------------------------------------------------------- loading
def load_scene(path: str | os.PathLike, max_texture_size: int = MAX_TEXTURE_SIZE) -> Scene:
    """Load an OBJ(+MTL), glTF or GLB asset into one world-space Scene.

    Every mesh instance of the node graph becomes triangles with its node transform applied
    (mirroring transforms flip the winding back). UVs are kept, converted to glTF convention.
    Maps larger than `max_texture_size` are downscaled with a warning. Zero-area triangles are
    dropped with a warning. Raises WarptexError (naming the file) for a missing or unreadable
    file, no triangles, textured parts none of which has UVs, or non-finite vertices or UVs.
    """
    import trimesh

    p = Path(path)
    if not p.exists():
        raise WarptexError("file not found", path)
    if p.is_dir():
        raise WarptexError("is a folder, not a mesh file", path)
    # trimesh drops what it cannot decode without a word: its files are checked first
    check_asset_files(p)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            # trimesh's numpy warnings on odd data are noise here: the checks below name the file
            warnings.simplefilter("ignore", RuntimeWarning)
            # process=False: keep the file's vertices exactly (no merging), so that export is faithful
            src = _load_trimesh(p)
    except Exception as e:
        raise WarptexError(f"cannot load as a mesh ({type(e).__name__}: {e})", path) from e

    materials: list[Material] = []
    material_index: dict[int, int] = {}  # id(trimesh material) -> index; glTF primitives share them
    geometry_materials: dict[str, int] = {}
    parts = []  # (world positions [n,3] f64, faces [t,3], uv [t,3,2] | None, normals [t,3,3] | None, mid, name,
    #            tangents [t,3,4] | None)
    skipped = set()

    for node in src.graph.nodes_geometry:
        transform, gname = src.graph[node]
        geom = src.geometry.get(gname)
        if not isinstance(geom, trimesh.Trimesh):
            if gname not in skipped:
                skipped.add(gname)
                warnings.warn(f"{path}: geometry {gname!r} has no triangles (a {type(geom).__name__}); ignored")
            continue
        if len(geom.faces) == 0:
            continue
        verts = np.asarray(geom.vertices, np.float64)
        faces = np.asarray(geom.faces, np.int64)
        if verts.ndim != 2 or verts.shape[1] != 3:
            raise WarptexError(f"mesh {gname!r} has vertex positions of shape {verts.shape}, not [N, 3]", path)
        if faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0 or faces.max() >= len(verts):
            raise WarptexError(f"mesh {gname!r} has faces that are not triangles of its {len(verts)} vertices", path)
        if not np.all(np.isfinite(verts)):
            raise WarptexError(f"mesh {gname!r} has non-finite (NaN or infinite) vertex positions", path)

        visual = geom.visual
        if gname not in geometry_materials:
            mat = getattr(visual, "material", None)
            key = id(mat) if mat is not None else id(geom)
            if key not in material_index:
                if mat is None and hasattr(visual, "main_color"):
                    mat = visual  # ColorVisuals: its main colour becomes the factor
                name = getattr(mat, "name", None)
                name = name if isinstance(name, str) and name else f"material_{len(materials)}"
                material_index[key] = len(materials)
                try:
                    materials.append(_convert_material(mat, name, path, max_texture_size))
                except WarptexError:
                    raise
                except (TypeError, ValueError, AttributeError, IndexError, KeyError) as e:
                    # trimesh hands on the file's material values unchecked (a factor of the wrong
                    # length, a string where a number belongs)
                    raise WarptexError(f"material {name!r} is malformed ({type(e).__name__}: {e})", path) from None
            geometry_materials[gname] = material_index[key]
        mid = geometry_materials[gname]

        uv = getattr(visual, "uv", None)
        corner_uv = None
        if uv is not None and len(uv) == len(verts):
            uv = np.asarray(uv, np.float64)
            if uv.ndim != 2 or uv.shape[1] < 2:
                raise WarptexError(f"mesh {gname!r} has texture coordinates with {uv.shape[-1] if uv.ndim else 0} "
                                   "component(s); UVs need 2", path)
            uv = uv[:, :2]
            if not np.all(np.isfinite(uv)):
                raise WarptexError(f"mesh {gname!r} has non-finite (NaN or infinite) UVs", path)
            corner_uv = uv[faces].copy()
            corner_uv[..., 1] = 1.0 - corner_uv[..., 1]  # trimesh is v-up, warptex is glTF v-down

        transform = np.asarray(transform, np.float64)
        world = verts @ transform[:3, :3].T + transform[:3, 3]
        corner_n = None
        if "vertex_normals" in geom._cache.cache:  # only normals that came from the file
            vn = np.asarray(geom._cache.cache["vertex_normals"], np.float64)
            if vn.shape == verts.shape:
                corner_n = (vn @ np.linalg.inv(transform[:3, :3])).reshape(-1, 3)[faces.reshape(-1)]
                corner_n = corner_n.reshape(-1, 3, 3)
        corner_t = None
        from .tangents import LOADED_NAME

        file_t = getattr(geom, "vertex_attributes", {}).get(LOADED_NAME)
        if file_t is not None and np.shape(file_t) == (len(verts), 4) and np.all(np.isfinite(file_t)):
            file_t = np.asarray(file_t, np.float64)
            tw = file_t[:, :3] @ transform[:3, :3].T
            tw /= np.maximum(np.linalg.norm(tw, axis=1, keepdims=True), 1e-20)
            # a mirroring transform reverses the handedness of the frame
            w = np.where(file_t[:, 3] < 0, -1.0, 1.0) * np.sign(np.linalg.det(transform[:3, :3]) or 1.0)
            corner_t = np.concatenate([tw, w[:, None]], axis=1)[faces]
        if np.linalg.det(transform[:3, :3]) < 0:
            # a mirroring node transform turns the winding inside out; glTF flips it back
            order = [0, 2, 1]
            faces = faces[:, order]
            corner_uv = None if corner_uv is None else corner_uv[:, order]
            corner_n = None if corner_n is None else corner_n[:, order]
            corner_t = None if corner_t is None else corner_t[:, order]
        parts.append((world, faces, corner_uv, corner_n, mid, gname, corner_t))

    if not parts:
        raise WarptexError("contains no triangle meshes", path)

    textured_parts = [q for q in parts if materials[q[4]].has_maps()]
    missing = sorted({q[5] for q in textured_parts if q[2] is None})
    if textured_parts and len(missing) == len({q[5] for q in textured_parts}):
        raise WarptexError(
            f"textured mesh(es) {', '.join(map(repr, missing))} have no UV coordinates; "
            "warptex keeps your UV layout and cannot texture a mesh without one",
            path,
        )
    if missing:
        warnings.warn(f"{path}: textured mesh(es) {missing} have no UVs; shaded with material factors only")

    positions, triangles, uvs, normals, mids, has_uv, tangents, file_tangents = [], [], [], [], [], [], [], []
    base = 0
    for world, faces, corner_uv, corner_n, mid, _, corner_t in parts:
        t = len(faces)
        positions.append(world)
        triangles.append(faces + base)
        base += len(world)
        textured = corner_uv is not None and materials[mid].has_maps()
        uvs.append(corner_uv if textured else np.zeros((t, 3, 2)))
        has_uv.append(np.full(t, textured))
        normals.append(corner_n if corner_n is not None else np.full((t, 3, 3), np.nan))
        mids.append(np.full(t, mid))
        tangents.append(corner_t if corner_t is not None and textured else np.zeros((t, 3, 4)))
        file_tangents.append(np.full(t, corner_t is not None and textured))
    positions = np.concatenate(positions)
    triangles = np.concatenate(triangles)
    uvs = np.concatenate(uvs)
    normals = np.concatenate(normals)
    mids = np.concatenate(mids)
    has_uv = np.concatenate(has_uv)
    tangents = np.concatenate(tangents)
    file_tangents = np.concatenate(file_tangents)

    corners = positions[triangles]  # [T, 3, 3] float64
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    twice_area = np.linalg.norm(cross, axis=1)
    used = positions[np.unique(triangles)]
    extent = float(np.ptp(used, axis=0).max()) if len(used) else 0.0
    reach = float(np.abs(used).max()) if len(used) else 0.0
    if not MIN_EXTENT <= extent or reach > MAX_COORDINATE:
        # float32 positions and cameras framed on the bounding sphere: a mesh of 1e-25 units renders
        # no pixel at all, one at 1e20 loses every vertex to rounding
        raise WarptexError(f"the asset is {extent:.3g} units across and reaches {reach:.3g} from the origin; "
                           f"warptex renders assets from {MIN_EXTENT:g} units across to {MAX_COORDINATE:g} "
                           "from the origin: rescale it", path)
    # zero area up to float64 rounding at the asset's scale
    degenerate = twice_area <= 1e-12 * max(extent, 1e-30) ** 2
    if degenerate.all():
        raise WarptexError("has no triangles with non-zero area", path)
    if degenerate.any():
        warnings.warn(f"{path}: dropped {int(degenerate.sum())} degenerate (zero-area) triangles", stacklevel=2)
        keep = ~degenerate
        triangles, uvs, normals, mids, has_uv = triangles[keep], uvs[keep], normals[keep], mids[keep], has_uv[keep]
        tangents, file_tangents = tangents[keep], file_tangents[keep]
        cross, twice_area = cross[keep], twice_area[keep]

    face_n = cross / twice_area[:, None]
    length = np.linalg.norm(normals, axis=2, keepdims=True)
    bad = ~np.isfinite(length) | (length < 1e-12)
    normals = np.where(bad, face_n[:, None, :], normals / np.where(bad, 1.0, length))

    used, inverse = np.unique(triangles, return_inverse=True)
    scene = Scene(
        positions=np.ascontiguousarray(positions[used], np.float32),
        triangles=np.ascontiguousarray(inverse.reshape(-1, 3), np.int32),
        uvs=np.ascontiguousarray(uvs, np.float32),
        normals=np.ascontiguousarray(normals, np.float32),
        material_ids=np.ascontiguousarray(mids, np.int32),
        has_uv=np.ascontiguousarray(has_uv, bool),
        materials=materials,
        source=src,
        path=str(path),
        geometry_materials=geometry_materials,
    )
    need = scene.needs_tangents()
    if need.any():
        from .tangents import compute_tangents

        computed = compute_tangents(scene.positions, scene.triangles, scene.uvs, scene.normals, need & ~file_tangents)
        # the file's tangents, made orthogonal to the corner normals (the shading frame needs it)
        t = tangents[:, :, :3]
        t = t - scene.normals * np.sum(scene.normals * t, axis=2, keepdims=True)
        t /= np.maximum(np.linalg.norm(t, axis=2, keepdims=True), 1e-20)
        keep = (need & file_tangents)[:, None, None]
        scene.tangents = np.where(keep, np.concatenate([t, tangents[:, :, 3:]], axis=2), computed).astype(np.float32)
    return scene


def _load_trimesh(p: Path):
    """trimesh's scene of a file, with glTF TANGENT attributes kept (warptex.tangents)."""
    import io

    import trimesh

    suffix = p.suffix.lower()
    if suffix in (".glb", ".gltf"):
        from .tangents import with_loadable_tangents

        data = with_loadable_tangents(p.read_bytes(), suffix == ".glb")
        if data is not None:
            resolver = trimesh.resolvers.FilePathResolver(str(p))
            return trimesh.load(io.BytesIO(data), file_type=suffix[1:], force="scene", process=False,
                                resolver=resolver)
    return trimesh.load(str(p), force="scene", process=False)
