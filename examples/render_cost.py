"""What one render of the paper's camera batch (36 views of 1024^2) costs, per shader.

    python examples/render_cost.py --device cuda:0

Renders the bundled asset (2048^2 maps) with each built-in shader and with a constant one (the
floor: G-buffer material read and colour write), 20 times each after a warm-up, and prints the
milliseconds per render and the G-buffer coverage, so the shading cost can be told from the
texture sampling and the memory traffic.
"""
import argparse
import copy
import time

import warp as wp

from warptex.cameras import fibonacci_cameras
from warptex.engine import Renderer
from warptex.lights import default_light_rig
from warptex.kernels.shading import (DEFAULT_LAUNCH_BOUNDS, LightRig, MaterialSample, SurfaceSample,
                                     make_shade_kernel, shader_by_name)
from warptex.procedural import default_scene


@wp.func
def constant(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    return wp.vec3(0.5)


@wp.func
def uv_only(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    return wp.vec3(surface.uv[0], surface.uv[1], 0.0)


def time_renders(renderer, cams, repeats, device, block=None):
    if block is not None:
        renderer.shade_block_dim = block
    renderer.render(cams)
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(repeats):
        renderer.render(cams)
    wp.synchronize_device(device)
    return 1e3 * (time.perf_counter() - t0) / repeats


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default=None)
    ap.add_argument("--views", type=int, default=36)
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--texture", type=int, default=2048)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    scene = default_scene(texture_size=args.texture, stand=False)
    c, r = scene.bounding_sphere()
    cams = fibonacci_cameras(c, r, args.views, args.resolution, args.resolution)
    base = Renderer(scene, device=args.device)
    device = base.device
    covered = float((base.uv_map(cams).material.numpy() >= 0).mean())
    print(f"{args.views} views of {args.resolution}^2, {args.texture}^2 maps, {covered:.1%} of pixels covered, "
          f"{wp.get_device(device).name}")
    print("| shader | ms per render | Gpx/s |")
    print("|---|---|---|")
    pixels = args.views * args.resolution**2
    for name, shader in [("standard (engine default)", "standard"), ("lambert", "lambert"), ("unlit", "unlit"),
                         ("uv only (no texture reads)", uv_only), ("constant", constant)]:
        renderer = base if shader == "standard" else Renderer(scene, shader=shader, device=device)
        ms = time_renders(renderer, cams, args.repeats, device)
        print(f"| {name} | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    # The standard shader under other register budgets (the engine uses DEFAULT_LAUNCH_BOUNDS).
    func = shader_by_name("standard")
    for label, lb, mr in (("unbounded", None, None), ("launch bounds (256, 3)", (256, 3), None),
                          ("launch bounds (128, 6)", (128, 6), None), ("max 72 registers", None, 72)):
        base._shade = make_shade_kernel(func, launch_bounds=lb, max_registers=mr)
        block = lb[0] if lb else 256
        ms = time_renders(base, cams, args.repeats, device, block)
        print(f"| standard, {label} | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    base._shade = make_shade_kernel(func, launch_bounds=DEFAULT_LAUNCH_BOUNDS)
    base.cache_samples = False
    ms = time_renders(base, cams, args.repeats, device, DEFAULT_LAUNCH_BOUNDS[0])
    print(f"| standard, no roughness / metallic sample cache | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    base.cache_samples = True
    # Without the roughness / metallic maps (their factors only): the cost of sampling them.
    lean = copy.deepcopy(scene)
    for m in lean.materials:
        m.roughness = m.metallic = None
    ms = time_renders(Renderer(lean, device=device), cams, args.repeats, device)
    print(f"| standard, base color map only | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    # Lighting and maps of issue 12: the point rig instead of the studio environment, and the
    # asset with a normal map (mapped once per camera batch in the G-buffer pass, so a render
    # should cost what the plain one does).
    ms = time_renders(Renderer(scene, lights=default_light_rig("none"), device=device), cams, args.repeats, device)
    print(f"| standard, --env none (three point lights + ambient) | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    from warptex.bench import bumpy_normal_map

    bumpy = copy.deepcopy(scene)
    for m in bumpy.materials:
        if m.base_color is not None:
            m.normal = bumpy_normal_map(m.base_color.shape[0])
    bumpy.tangents = None
    ms = time_renders(Renderer(bumpy, device=device), cams, args.repeats, device)
    print(f"| standard, with a normal map | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    print(f"(the engine's default register budget: launch bounds {DEFAULT_LAUNCH_BOUNDS})")


if __name__ == "__main__":
    main()
