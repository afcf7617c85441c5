"""Unity Mobile/Diffuse: Lambert diffuse,
albedo * (occlusion * (ambient + irradiance_env(n)) + sum_i max(n.l_i, 0) * color_i) + emissive.

Unity's light convention: a white surface lit head-on by a light of color c shows c (no 1/pi).
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

from ..environment import sh9_irradiance  # noqa: E402
from ..shading import LightRig, MaterialSample, SurfaceSample  # noqa: E402


@wp.func
def lambert(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    irradiance = lights.ambient
    if lights.environment.levels > 0:
        irradiance = irradiance + sh9_irradiance(lights.environment, surface.normal)
    irradiance = irradiance * material.occlusion
    for i in range(lights.count):
        irradiance = irradiance + lights.colors[i] * wp.max(wp.dot(surface.normal, lights.directions[i]), 0.0)
    return wp.cw_mul(material.base_color, irradiance) + material.emissive
