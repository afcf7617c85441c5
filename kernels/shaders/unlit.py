"""Unlit shader: base color + emissive, no lighting (the texture itself is what the camera sees)."""
import warp as wp

wp.set_module_options({"enable_backward": False})

from ..shading import LightRig, MaterialSample, SurfaceSample  # noqa: E402


@wp.func
def unlit(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    return material.base_color + material.emissive
