"""Unity Standard (metallic setup): GGX / height-correlated Smith / Schlick specular, Lambert diffuse,
uniform ambient with a Unity-style ambient specular term, and image-based lighting (SH9 diffuse +
split-sum specular) when the rig has an environment. `pbr_lighting` is shared with specular.py.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

from ..environment import environment_lighting  # noqa: E402
from ..shading import LightRig, MaterialSample, SurfaceSample  # noqa: E402

MIN_ROUGHNESS = wp.constant(0.045)  # perceptual; below this GGX is a near-delta and float32 breaks
DIELECTRIC_F0 = wp.constant(0.04)
PI = wp.constant(3.14159265358979)


@wp.func
def pow5(x: float) -> float:
    """x^5 by multiplication (Unity's Pow5): the general pow is a log and an exp per call."""
    x2 = x * x
    return x2 * x2 * x


@wp.func
def pbr_lighting(
    surface: SurfaceSample,
    view_dir: wp.vec3,
    lights: LightRig,
    diffuse_albedo: wp.vec3,
    f0: wp.vec3,
    perceptual_roughness: float,
    reflectivity: float,
    occlusion: float,
) -> wp.vec3:
    """Unity BRDF1-like lighting in Unity's convention (light color = radiance a white Lambert
    surface shows head-on; the specular lobe is scaled by pi to match):

    direct  = sum_i color_i * (diffuse_albedo + pi * D * Vis * F) * max(n.l_i, 0)
        D: GGX with alpha = perceptual_roughness^2; Vis: height-correlated Smith GGX;
        F: Schlick with l.h
    ambient = ambient * occlusion * (diffuse_albedo + lerp(f0, grazing, (1 - n.v)^5) / (alpha^2 + 1))
        grazing = saturate(1 - perceptual_roughness + reflectivity)  (Unity's FresnelLerp and
        surfaceReduction, with the uniform ambient standing in for the reflection probe)
    ibl     = occlusion * environment_lighting(...)  (kernels/environment.py; 0 without an environment)
    """
    n = surface.normal
    nv = wp.max(wp.dot(n, view_dir), 1.0e-4)
    pr = wp.clamp(perceptual_roughness, MIN_ROUGHNESS, 1.0)
    a = pr * pr
    a2 = a * a
    color = wp.vec3(0.0)
    for i in range(lights.count):
        l = lights.directions[i]
        nl = wp.dot(n, l)
        if nl > 0.0:
            h = wp.normalize(l + view_dir)
            nh = wp.max(wp.dot(n, h), 0.0)
            lh = wp.max(wp.dot(l, h), 0.0)
            d = nh * nh * (a2 - 1.0) + 1.0
            ndf = a2 / (PI * d * d)
            vis = 0.5 / (nl * wp.sqrt(nv * nv * (1.0 - a2) + a2) + nv * wp.sqrt(nl * nl * (1.0 - a2) + a2))
            fresnel = f0 + (wp.vec3(1.0) - f0) * pow5(1.0 - lh)
            color = color + wp.cw_mul(lights.colors[i], diffuse_albedo + fresnel * (PI * ndf * vis)) * nl
    grazing = wp.clamp(1.0 - pr + reflectivity, 0.0, 1.0)
    ambient_spec = (f0 + (wp.vec3(grazing) - f0) * pow5(1.0 - nv)) / (a2 + 1.0)
    indirect = wp.cw_mul(lights.ambient, diffuse_albedo + ambient_spec)
    if lights.environment.levels > 0:
        indirect = indirect + environment_lighting(lights.environment, n, view_dir, diffuse_albedo, f0,
                                                   perceptual_roughness)
    return color + indirect * occlusion


@wp.func
def standard(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    """F0 = lerp(0.04, base, metallic); diffuse albedo = base * (1 - metallic); + emissive."""
    metallic = wp.clamp(material.metallic, 0.0, 1.0)
    base = material.base_color
    f0 = wp.vec3(DIELECTRIC_F0) + (base - wp.vec3(DIELECTRIC_F0)) * metallic
    reflectivity = DIELECTRIC_F0 + (1.0 - DIELECTRIC_F0) * metallic
    lit = pbr_lighting(
        surface, view_dir, lights, base * (1.0 - metallic), f0, material.roughness, reflectivity, material.occlusion
    )
    return lit + material.emissive
