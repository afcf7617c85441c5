"""`--texture-size`: the asset's optimizable maps resampled to a chosen resolution before
optimizing, so the optimized (and written) maps have that resolution."""
from __future__ import annotations

import copy

from .textures import MAP_NAMES

MIN_TEXTURE_SIZE = 4
# The engine's mip chains hold 14 levels (textures.MAX_MIP_LEVELS): 8192^2 is the largest map.
MAX_TEXTURE_SIZE = 8192


def resampled_shape(height: int, width: int, size: int) -> tuple[int, int]:
    """(H, W) with the longer side `size` and the aspect ratio kept (each side at least 1)."""
    scale = size / max(height, width)
    return max(1, round(height * scale)), max(1, round(width * scale))


def resample_scene_maps(scene, size: int):
    """A copy of `scene` whose base color, roughness and metallic maps have `size` texels on their
    longer side (box filter down, bilinear up: `scene.resize_map`); the maps kept only for
    export (normal, occlusion, emissive) keep their own sizes. The export then writes the new
    size: the original sizes of the resampled maps are forgotten. Materials without maps stay
    factor-only. Geometry and the loaded source are shared, not copied."""
    from .scene import resize_map

    out = copy.copy(scene)
    out.materials = []
    for mat in scene.materials:
        mat = copy.copy(mat)
        mat.original_sizes = dict(mat.original_sizes)
        for name in MAP_NAMES:
            image = getattr(mat, name)
            if image is not None:
                setattr(mat, name, resize_map(image, *resampled_shape(*image.shape[:2], size)))
        # Carried beside the maps they belong to, so the exporter packs them at the new size.
        if mat.base_color is not None and mat.base_color_alpha is not None:
            mat.base_color_alpha = resize_map(mat.base_color_alpha, *mat.base_color.shape[:2])
        packed = mat.roughness if mat.roughness is not None else mat.metallic
        if packed is not None and mat.metallic_roughness_r is not None:
            mat.metallic_roughness_r = resize_map(mat.metallic_roughness_r, *packed.shape[:2])
        for key in ("base_color", "metallic_roughness", "roughness", "metallic"):
            mat.original_sizes.pop(key, None)
        out.materials.append(mat)
    return out


__all__ = ["resample_scene_maps", "resampled_shape", "MIN_TEXTURE_SIZE", "MAX_TEXTURE_SIZE"]
