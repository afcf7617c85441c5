"""The CLI's file-level jobs: read inputs, check them all before any work, run, write outputs.

Every input is read and checked before the first render, and the output folder is only created
once there is something to write, so a bad input leaves nothing behind (not even the folder).
"""
from __future__ import annotations

import json
import math
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from .errors import WarptexError

_EXR_MAGIC = b"\x76\x2f\x31\x01"
# Two sizes have "the same aspect ratio" when scaling one to the other's width misses the other's
# height by at most this fraction (or one pixel: small images round their sizes).
ASPECT_TOLERANCE = 0.01


def load_asset(asset: str):
    """`asset` path (GLB, glTF, OBJ), or 'default' for the bundled procedural asset -> Scene."""
    if asset == "default":
        from .procedural import default_scene

        return default_scene()
    from .scene import load_scene

    return load_scene(asset)


def resolve_device_arg(device: str | None) -> str:
    """The --device option as a Warp device string; an unknown one is a user error, not a traceback."""
    from .device import resolve_device

    try:
        return resolve_device(device)
    except ValueError as exc:  # resolve_device raises ValueError, not WarptexError
        raise WarptexError(f"--device: {exc}") from None


def make_renderer(scene, shader: str, supersample: int, device: str | None, ldr: bool = True,
                  environment: str = "studio", environment_intensity: float = 1.0):
    """The CLI's engine. LDR by default: targets and renders travel as 8-bit PNGs, which cannot
    hold highlights above 1, so the engine saturates like an 8-bit framebuffer (`--hdr`: off).
    environment: --env (studio, none or an equirectangular .exr / .hdr), times --env-intensity."""
    from .engine import Renderer
    from .lights import default_light_rig

    lights = default_light_rig(environment, environment_intensity)
    return Renderer(scene, shader=shader, supersample=supersample, device=resolve_device_arg(device), ldr=ldr,
                    lights=lights)


def _environment_args(args) -> dict:
    return {"environment": getattr(args, "env", "studio"), "environment_intensity": getattr(args, "env_intensity", 1.0)}


def check_out_dir(out: str, force: bool) -> Path:
    """Check, without creating anything, that `out` can become the output folder.

    A non-empty folder is refused unless `force`: a second run must not mix its files in.
    """
    path = Path(out)
    if path.exists():
        if not path.is_dir():
            raise WarptexError("output path exists and is not a folder", out)
        if any(path.iterdir()) and not force:
            raise WarptexError("output folder is not empty (use --force to write into it)", out)
        if not os.access(path, os.W_OK | os.X_OK):
            raise WarptexError("output folder is not writable", out)
        return path
    # The folder will be created: its nearest existing ancestor must be a writable folder.
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise WarptexError(f"cannot create the output folder: {ancestor} is not a folder", out)
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise WarptexError(f"cannot create the output folder: {ancestor} is not writable", out)
    return path


def prepare_out_dir(out: str, force: bool) -> Path:
    """`check_out_dir`, then create the folder."""
    path = check_out_dir(out, force)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WarptexError(f"cannot create the output folder: {exc.strerror or exc}", out) from None
    return path


# ----------------------------------------------------------------------------------------------
# render


def render_job(args) -> int:
    from .cameras import fibonacci_cameras, load_cameras, save_cameras
    from .imageio import write_exr, write_png

    out = check_out_dir(args.out, force=True)  # rendering into an existing folder is fine
    if args.cameras and args.resolution is not None:
        raise WarptexError("--resolution applies to --views only (the cameras file sets the size)", args.cameras)
    device = resolve_device_arg(args.device)
    scene = load_asset(args.asset)
    if args.cameras:
        cameras, _ = load_cameras(args.cameras)
    else:
        resolution = 512 if args.resolution is None else args.resolution
        center, radius = scene.bounding_sphere()
        cameras = fibonacci_cameras(center, radius, args.views, resolution, resolution)
    renderer = make_renderer(scene, args.shader, args.supersample, device, ldr=not getattr(args, "hdr", False),
                             **_environment_args(args))
    images = renderer.render_numpy(cameras)  # [V,H,W,4] linear rgb premultiplied by coverage
    out = prepare_out_dir(out, force=True)
    names = []
    for v, image in enumerate(images):
        names.append(f"view_{v:03d}.png")
        # PNG alpha is straight (unassociated) by the PNG spec: divide the coverage back out,
        # read_targets multiplies it in again. EXR alpha is associated, so EXR keeps the render.
        write_png(out / names[-1], straight_alpha(image), bits=8, srgb=True)
        if args.exr:
            write_exr(out / f"view_{v:03d}.exr", image)
    save_cameras(out / "transforms.json", cameras, file_paths=names)
    print(f"wrote {len(images)} views of {cameras.width}x{cameras.height} to {out}/")
    return 0


def straight_alpha(image: np.ndarray) -> np.ndarray:
    """[H,W,4] premultiplied rgba -> straight rgba (rgb / alpha, 0 where alpha is 0)."""
    alpha = image[..., 3:4]
    safe = np.where(alpha > 1e-6, alpha, 1.0)
    rgb = np.where(alpha > 1e-6, image[..., :3] / safe, 0.0)
    return np.concatenate([np.clip(rgb, 0.0, None), alpha], axis=-1).astype(np.float32)


# ----------------------------------------------------------------------------------------------
# targets


def _is_exr(path) -> bool:
    with open(path, "rb") as f:
        return f.read(4) == _EXR_MAGIC


def _same_aspect(h: int, w: int, H: int, W: int) -> bool:
    return abs(h * W / w - H) <= max(1.0, ASPECT_TOLERANCE * H) and abs(w * H / h - W) <= max(1.0, ASPECT_TOLERANCE * W)


def _fit(image: np.ndarray, H: int, W: int, path, what: str) -> np.ndarray:
    """`image` [h,w] or [h,w,C] at the camera's H x W: resized (with a warning) when only the size
    differs, an error naming the file when the aspect ratio differs."""
    h, w = image.shape[:2]
    if (h, w) == (H, W):
        return image
    if not _same_aspect(h, w, H, W):
        raise WarptexError(f"{what} is {w}x{h} but the camera is {W}x{H} (another aspect ratio)", path)
    from skimage.transform import resize

    warnings.warn(f"{path}: {what} resized from {w}x{h} to the camera's {W}x{H}")
    return resize(image, (H, W) + image.shape[2:], order=1, anti_aliasing=h > H or w > W,
                  preserve_range=True).astype(np.float32)


def _raw_frames(json_path) -> list[dict]:
    """The frames as written in the file (load_cameras replaces `mask_path` with the resolved
    path, None when missing, so the name of a missing mask is only found here)."""
    path = Path(json_path)
    if path.is_dir():
        path = path / "transforms.json"
    return json.loads(path.read_text(encoding="utf-8"))["frames"]


def read_targets(cameras, frames, json_path):
    """Targets [V,H,W,3] linear float32 and masks [V,H,W] float32 from the frames of a transforms.json.

    The mask is the frame's `mask_path` image if it names one, else the target's alpha, else 1.
    Targets with alpha are premultiplied by it (PNG alpha is straight, EXR alpha is taken as
    associated), the convention of the engine's renders. A target or mask of the camera's aspect
    ratio but another size is resized with a warning; another aspect ratio, a missing or
    unreadable file, NaN values or a frame without a target are errors naming the file.
    """
    from .imageio import read_image, read_target

    json_path = Path(json_path)
    json_file = json_path / "transforms.json" if json_path.is_dir() else json_path
    folder = json_file.parent
    raw_frames = _raw_frames(json_path)
    V, H, W = len(cameras), cameras.height, cameras.width
    without = [v for v, raw in enumerate(raw_frames) if not isinstance(raw.get("file_path"), str) or not raw["file_path"]]
    if len(frames) != V or len(raw_frames) != V or without:
        named = len(raw_frames) - len(without)
        raise WarptexError(f"{V} cameras but {named} frames name a target image"
                           + (f" (frame(s) {without} have no file_path)" if without else ""), json_file)

    targets = np.zeros((V, H, W, 3), np.float32)
    masks = np.ones((V, H, W), np.float32)
    for v, (frame, raw) in enumerate(zip(frames, raw_frames)):
        path = frame.get("image_path")
        if path is None:
            raise WarptexError(f"target image not found (frame {v} of {json_file.name})", folder / raw["file_path"])
        rgb, alpha = read_target(path)
        if alpha is None:
            rgb = _fit(rgb, H, W, path, "image")
        else:
            rgba = _fit(np.concatenate([rgb, alpha[..., None]], axis=-1), H, W, path, "image")
            rgb, alpha = rgba[..., :3], np.clip(rgba[..., 3], 0.0, 1.0)
            if not _is_exr(path):
                rgb = rgb * alpha[..., None]
        mask = alpha
        mask_name = raw.get("mask_path")
        if isinstance(mask_name, str) and mask_name:
            mask_path = frame.get("mask_path")
            if mask_path is None:
                raise WarptexError(f"mask image not found (frame {v} of {json_file.name})", folder / mask_name)
            m = read_image(mask_path)
            if not np.isfinite(m).all():
                raise WarptexError("mask image contains NaN or infinite values", mask_path)
            # Grey or RGB: the first channel; with alpha, times the alpha (a cut-out white mask).
            mask = m[..., 0] * (m[..., -1] if m.shape[2] in (2, 4) else 1.0)
            mask = _fit(mask.astype(np.float32), H, W, mask_path, "mask")
        targets[v] = rgb
        if mask is not None:
            masks[v] = np.clip(mask, 0.0, 1.0)
    return targets, masks


# ----------------------------------------------------------------------------------------------
# optimize


def _parse_maps(text: str | None):
    from .textures import MAP_NAMES

    if text is None:
        return None
    maps = tuple(m.strip() for m in text.split(",") if m.strip())
    unknown = [m for m in maps if m not in MAP_NAMES]
    if unknown or not maps:
        raise WarptexError(f"--maps: unknown map(s) {unknown or [text]}; maps are {', '.join(MAP_NAMES)}")
    return maps


def optimize_job(args) -> int:
    """Returns the exit code: 0 when done, 130 when interrupted (the last step's results are written)."""
    from .cameras import load_cameras
    from .config import preset
    from .initialization import initial_textures
    from .optimize import optimize
    from .outputs import write_outputs

    # Every input is read and checked before any work; OUT is created only when the results exist.
    out = check_out_dir(args.out, args.force)
    overrides = {k: v for k, v in dict(steps=args.steps, texture_lr=args.texture_lr, grid_lr=args.grid_lr,
                                      uncertainty_lr=args.uncertainty_lr, seed=args.seed).items() if v is not None}
    maps = _parse_maps(args.maps)
    if maps is not None:
        overrides["maps"] = maps
    try:
        config = preset(args.preset, **overrides)
    except ValueError as exc:
        raise WarptexError(str(exc)) from None
    device = resolve_device_arg(args.device)
    scene = load_asset(args.asset)
    cameras, frames = load_cameras(args.cameras)
    targets, masks = read_targets(cameras, frames, args.cameras)
    renderer = make_renderer(scene, args.shader, args.supersample, device, ldr=not getattr(args, "hdr", False),
                             **_environment_args(args))
    have = [n for n in config.maps if renderer.textures.layouts[n].size > 0]
    if not have:
        raise WarptexError(f"the asset has none of the maps to optimize ({', '.join(config.maps)}): "
                           "it has no texture images", None if args.asset == "default" else args.asset)

    method = getattr(args, "init", "asset")
    try:
        start = initial_textures(renderer, cameras, targets, masks, method=method)
        result = optimize(renderer, cameras, targets, masks, config=config, textures=start, progress=not args.quiet)
    except WarptexError as exc:
        # The optimizer's input errors (e.g. a camera that sees nothing) are about the cameras file.
        if exc.path is None:
            raise WarptexError(exc.problem, args.cameras) from None
        raise
    out = prepare_out_dir(out, force=True)
    write_outputs(out, scene, renderer, cameras, targets, result, before_textures=start,
                  fill_unseen=getattr(args, "fill_unseen", False))
    if result.interrupted:
        print(f"warptex: interrupted after {result.steps_done} of {config.steps} steps: the textures of the "
              f"last finished step are written to {out}/", file=sys.stderr)
        return 130
    print(f"done: {config.steps} steps; results in {out}/")
    return 0


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def _finite_or_none(obj):
    # JSON has no NaN / Infinity: a diverged loss is written as null instead of invalid JSON.
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    return obj


def write_json(path, obj) -> None:
    """Atomic JSON write (numpy scalars and arrays allowed; NaN and infinities become null)."""
    from .imageio import atomic_write

    text = json.dumps(_finite_or_none(json.loads(json.dumps(obj, default=_json_default))), indent=1)

    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)

    atomic_write(path, write)
