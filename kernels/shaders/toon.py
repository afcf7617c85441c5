"""Cartoon shader (the paper's custom-shader case): 3 hard diffuse bands per light plus a rim light.

Bands and rim depend only on geometry and lights, so the image stays linear in the albedo and
finite differences on the base color map remain well behaved.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

from ..environment import sh9_irradiance  # noqa: E402
from ..shading import LightRig, MaterialSample, SurfaceSample  # noqa: E402

TOON_BANDS = wp.constant(3.0)  # n.l in (0, 1/3] -> 1/3, (1/3, 2/3] -> 2/3, (2/3, 1] -> 1
RIM_START = wp.constant(0.6)  # rim ramps in as 1 - n.v goes from RIM_START to RIM_END
RIM_END = wp.constant(0.75)
RIM_STRENGTH = wp.constant(0.5)  # rim adds RIM_STRENGTH * albedo at full strength


@wp.func
def toon(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    n = surface.normal
    irradiance = lights.ambient
    if lights.environment.levels > 0:
        irradiance = irradiance + sh9_irradiance(lights.environment, n)
    irradiance = irradiance * material.occlusion
    for i in range(lights.count):
        band = wp.ceil(wp.max(wp.dot(n, lights.directions[i]), 0.0) * TOON_BANDS) / TOON_BANDS
        irradiance = irradiance + lights.colors[i] * band
    rim = RIM_STRENGTH * wp.smoothstep(RIM_START, RIM_END, 1.0 - wp.max(wp.dot(n, view_dir), 0.0))
    return wp.cw_mul(material.base_color, irradiance + wp.vec3(rim)) + material.emissive
