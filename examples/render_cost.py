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
from warptex.kernels.shading import LightRig, MaterialSample, SurfaceSample
from warptex.procedural import default_scene


@wp.func
def constant(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    return wp.vec3(0.5)


@wp.func
def uv_only(surface: SurfaceSample, view_dir: wp.vec3, lights: LightRig, material: MaterialSample) -> wp.vec3:
    return wp.vec3(surface.uv[0], surface.uv[1], 0.0)


def time_renders(renderer, cams, repeats, device):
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
    for name, shader in [("standard", "standard"), ("lambert", "lambert"), ("unlit", "unlit"),
                         ("uv only (no texture reads)", uv_only), ("constant", constant)]:
        renderer = base if shader == "standard" else Renderer(scene, shader=shader, device=device)
        ms = time_renders(renderer, cams, args.repeats, device)
        print(f"| {name} | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)
    # Without the roughness / metallic maps (their factors only): the cost of sampling them.
    lean = copy.deepcopy(scene)
    for m in lean.materials:
        m.roughness = m.metallic = None
    ms = time_renders(Renderer(lean, device=device), cams, args.repeats, device)
    print(f"| standard, base color map only | {ms:.3f} | {pixels / ms / 1e6:.1f} |", flush=True)


if __name__ == "__main__":
    main()
