"""Unity Standard (Specular setup) on the metallic-roughness maps: base color = diffuse albedo, the
metallic map read as a gray specular color (F0 = s), smoothness = 1 - roughness map.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

from ..shading import LightRig, MaterialSample, SurfaceSample  # noqa: E402
from .standard import pbr_lighting  # noqa: E402


@wp.func
def specular(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    """F0 = (s, s, s) with s = saturate(metallic); diffuse albedo = base * (1 - s) (Unity's
    EnergyConservationBetweenDiffuseAndSpecular with a gray specular color); + emissive."""
    s = wp.clamp(material.metallic, 0.0, 1.0)
    lit = pbr_lighting(
        surface, view_dir, lights, material.base_color * (1.0 - s), wp.vec3(s), material.roughness, s,
        material.occlusion,
    )
    return lit + material.emissive
