"""The CLI's file-level jobs: read inputs, check them all before any work, run, write outputs.

All checks happen before the first render, so a bad input leaves nothing written.
"""
from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np

from .errors import WarptexError


def load_asset(asset: str):
    """`asset` path, or 'default' for the bundled procedural asset."""
    if asset == "default":
        from .procedural import default_scene

        return default_scene()
    from .scene import load_scene

    return load_scene(asset)


def prepare_out_dir(out: str, force: bool) -> Path:
    """Refuse a non-empty output folder unless forced: a second run must not mix its files in."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise WarptexError("output path exists and is not a folder", out)
    if path.exists() and any(path.iterdir()) and not force:
        raise WarptexError("output folder is not empty (use --force to write into it)", out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def render_job(args) -> None:
    from .cameras import fibonacci_cameras, load_cameras, save_cameras
    from .engine import Renderer
    from .imageio import write_exr, write_png

    scene = load_asset(args.asset)
    if args.cameras:
        cameras, _ = load_cameras(args.cameras)
    else:
        if args.views < 1 or args.resolution < 8:
            raise WarptexError("--views must be >= 1 and --resolution >= 8")
        center, radius = scene.bounding_sphere()
        cameras = fibonacci_cameras(center, radius, args.views, args.resolution, args.resolution)
    renderer = Renderer(scene, shader=args.shader, supersample=args.supersample, device=args.device)
    images = renderer.render_numpy(cameras)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for v, image in enumerate(images):
        names.append(f"view_{v:03d}.png")
        write_png(out / names[-1], image, bits=8, srgb=True)
        if args.exr:
            write_exr(out / f"view_{v:03d}.exr", image)
    save_cameras(out / "transforms.json", cameras, file_paths=names)
    print(f"wrote {len(images)} views of {cameras.width}x{cameras.height} to {out}/")


def read_targets(cameras, frames, json_path: str):
    """Targets [V,H,W,3] linear and masks [V,H,W] from the frames of a transforms.json.

    A target of the camera's aspect ratio but another size is resized (with a warning); another
    aspect ratio is an error naming the file. Alpha, or the frame's mask image, is the mask.
    """
    from skimage.transform import resize

    from .imageio import read_image, read_target

    if len(frames) != len(cameras):
        raise WarptexError(f"{len(cameras)} cameras but {len(frames)} frames", json_path)
    H, W = cameras.height, cameras.width
    targets = np.zeros((len(frames), H, W, 3), np.float32)
    masks = np.ones((len(frames), H, W), np.float32)
    for v, frame in enumerate(frames):
        path = frame.get("image_path")
        if not path or not os.path.exists(path):
            raise WarptexError(f"frame {v}: target image {frame.get('file_path')!r} not found", json_path)
        rgb, alpha = read_target(path)
        mask = alpha
        if frame.get("mask_path"):
            m = read_image(frame["mask_path"])
            mask = m[..., 0] if m.ndim == 3 else m
        h, w = rgb.shape[:2]
        if (h, w) != (H, W):
            if abs(h * W - w * H) > max(h, w) * 0.01 * max(H, W):
                raise WarptexError(f"image is {w}x{h} but the camera is {W}x{H} (another aspect ratio)", path)
            warnings.warn(f"{path}: resized from {w}x{h} to the camera's {W}x{H}")
            rgb = resize(rgb, (H, W, 3), order=1, anti_aliasing=True).astype(np.float32)
            if mask is not None:
                mask = resize(mask, (H, W), order=1, anti_aliasing=True).astype(np.float32)
        if mask is not None and mask.shape != (H, W):
            raise WarptexError(f"mask is {mask.shape[1]}x{mask.shape[0]}, target is {W}x{H}", frame.get("mask_path") or path)
        if not np.isfinite(rgb).all():
            raise WarptexError("image contains NaN or infinite values", path)
        targets[v] = rgb
        if mask is not None:
            masks[v] = np.clip(mask, 0.0, 1.0)
    return targets, masks


def optimize_job(args) -> None:
    from .cameras import load_cameras
    from .config import preset
    from .engine import Renderer
    from .optimize import optimize
    from .outputs import write_outputs

    # Every input is read and checked before the output folder is touched.
    scene = load_asset(args.asset)
    cameras, frames = load_cameras(args.cameras)
    targets, masks = read_targets(cameras, frames, args.cameras)
    overrides = {k: v for k, v in dict(steps=args.steps, texture_lr=args.texture_lr, grid_lr=args.grid_lr,
                                      uncertainty_lr=args.uncertainty_lr, seed=args.seed).items() if v is not None}
    if args.maps:
        overrides["maps"] = tuple(m.strip() for m in args.maps.split(",") if m.strip())
    config = preset(args.preset, **overrides)
    renderer = Renderer(scene, shader=args.shader, supersample=args.supersample, device=args.device)
    out = prepare_out_dir(args.out, args.force)
    result = optimize(renderer, cameras, targets, masks, config=config, progress=not args.quiet)
    write_outputs(out, scene, renderer, cameras, targets, result)
    if result.interrupted:
        print(f"interrupted at step {result.steps_done}: the textures of that step are written to {out}/")
    else:
        print(f"done: {config.steps} steps; results in {out}/")


def write_json(path, obj) -> None:
    """Atomic JSON write."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)
