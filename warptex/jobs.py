"""The CLI's file-level jobs: read inputs, check them all before any work, run, write outputs.

Every input is read and checked before the first render, and the output folder is only created
once there is something to write, so a bad input leaves nothing behind (not even the folder).
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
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


def make_renderer(scene, shader: str, supersample: int, device: str | None, ldr: bool = True, engine: str = "warp",
                  environment: str | None = None, environment_intensity: float = 1.0):
    """The CLI's engine (`--engine`: warptex.engines). LDR by default: targets and renders travel
    as 8-bit PNGs, which cannot hold highlights above 1, so the engine saturates like an 8-bit
    framebuffer (`--hdr`: off). environment: --env (studio, none or an equirectangular .exr /
    .hdr), times --env-intensity; None: the studio, both engines' default."""
    from .engines import make_engine
    from .lights import DEFAULT_ENVIRONMENT, default_light_rig

    if environment is None:
        environment = DEFAULT_ENVIRONMENT
    lights = default_light_rig(environment, environment_intensity)
    return make_engine(engine, scene, shader=shader, supersample=supersample, device=resolve_device_arg(device),
                       ldr=ldr, lights=lights)


def _engine_args(args) -> dict:
    return {"engine": getattr(args, "engine", "warp"), "environment": getattr(args, "env", None),
            "environment_intensity": getattr(args, "env_intensity", 1.0)}


def check_out_dir(out: str, force: bool) -> Path:
    """Check, without creating anything, that `out` can become an output folder (the rules of
    `run_folder.RunFolder.check` for optimize's outputs). Jobs use RunFolder itself, which also
    stages and commits; this stays for callers that write into a folder directly."""
    from .run_folder import OPTIMIZE_OUTPUTS, RunFolder

    return RunFolder(out, OPTIMIZE_OUTPUTS, force=force).check().path


def prepare_out_dir(out: str, force: bool) -> Path:
    """`check_out_dir`, then create the folder."""
    path = check_out_dir(out, force)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WarptexError(f"cannot create the output folder: {exc.strerror or exc}", out) from None
    return path


def _input_paths(asset: str, cameras: str | None = None, frames=()) -> tuple:
    """The files a job reads (for the inside-OUT check): the asset, the cameras file, targets, masks."""
    paths = [None if asset == "default" else asset, cameras]
    for frame in frames:
        paths += [frame.get("image_path"), frame.get("mask_path")]
    return tuple(p for p in paths if p)


# ----------------------------------------------------------------------------------------------
# render


def render_job(args) -> int:
    from .cameras import fibonacci_cameras, load_cameras, save_cameras
    from .imageio import write_exr, write_png
    from .limits import check_view_pixels
    from .run_folder import RENDER_OUTPUTS, RunFolder

    # rendering into an existing folder is fine: it replaces the previous render there, as a whole
    folder = RunFolder(args.out, RENDER_OUTPUTS, replace_previous=True,
                       inputs=_input_paths(args.asset, args.cameras)).check()
    if args.cameras and args.resolution is not None:
        raise WarptexError("--resolution applies to --views only (the cameras file sets the size)", args.cameras)
    if not args.cameras:
        resolution = 512 if args.resolution is None else args.resolution
        check_view_pixels(args.views, resolution, resolution, args.supersample, "--views x --resolution")
    device = resolve_device_arg(args.device)
    scene = load_asset(args.asset)
    if args.cameras:
        cameras, _ = load_cameras(args.cameras)
        check_view_pixels(len(cameras), cameras.width, cameras.height, args.supersample, args.cameras)
    else:
        center, radius = scene.bounding_sphere()
        cameras = fibonacci_cameras(center, radius, args.views, resolution, resolution)
    renderer = make_renderer(scene, args.shader, args.supersample, device, ldr=not getattr(args, "hdr", False),
                             **_engine_args(args))
    images = renderer.render_numpy(cameras)  # [V,H,W,4] linear rgb premultiplied by coverage
    empty = [v for v in range(len(images)) if not (images[v, ..., 3] > 0).any()]
    if len(empty) == len(images):
        # e.g. an asset far below the rasterizer's sub-pixel precision: nothing to write
        where = args.cameras if args.cameras else (None if args.asset == "default" else args.asset)
        raise WarptexError(f"no view covers a single pixel of the asset (extent "
                           f"{float(np.ptp(scene.positions, axis=0).max()):.3g})", where)
    if empty:
        warnings.warn(f"{args.cameras or args.asset}: view(s) {empty[:10]} cover no pixel of the asset")
    stage = folder.stage()
    try:
        names = []
        for v, image in enumerate(images):
            names.append(f"view_{v:03d}.png")
            # PNG alpha is straight (unassociated) by the PNG spec: divide the coverage back out,
            # read_targets multiplies it in again. EXR alpha is associated, so EXR keeps the render.
            write_png(stage / names[-1], straight_alpha(image), bits=8, srgb=True)
            if args.exr:
                write_exr(stage / f"view_{v:03d}.exr", image)
        save_cameras(stage / "transforms.json", cameras, file_paths=names)
        folder.commit({"command": "render"})
    except BaseException:
        folder.abort()
        raise
    print(f"wrote {len(images)} views of {cameras.width}x{cameras.height} to {folder.path}/")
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


def _fit(image: np.ndarray, H: int, W: int, path, what: str, original=None) -> np.ndarray:
    """`image` [h,w] or [h,w,C] at the camera's H x W: resized (with a warning) when only the size
    differs, an error naming the file when the aspect ratio differs."""
    h, w = image.shape[:2]
    w0, h0 = original or (w, h)  # the file's size, when read_image already reduced it
    if not _same_aspect(h0, w0, H, W):
        raise WarptexError(f"{what} is {w0}x{h0} but the camera is {W}x{H} (another aspect ratio)", path)
    if (w0, h0) != (W, H):
        warnings.warn(f"{path}: {what} resized from {w0}x{h0} to the camera's {W}x{H}")
    if (h, w) == (H, W):
        return image
    from skimage.transform import resize

    return resize(image, (H, W) + image.shape[2:], order=1, anti_aliasing=h > H or w > W,
                  preserve_range=True).astype(np.float32)


def _image_size(path) -> tuple[int, int] | None:
    """(width, height) from the file's header, None when the header cannot tell (read_image then
    names the problem)."""
    from .cameras import _image_size as header_size

    try:
        return header_size(str(path))
    except Exception:
        return None


def _raw_frames(json_path) -> list[dict]:
    """The frames as written in the file (load_cameras replaces `mask_path` with the resolved
    path, None when missing, so the name of a missing mask is only found here)."""
    path = Path(json_path)
    if path.is_dir():
        path = path / "transforms.json"
    from .cameras import read_json

    return read_json(path, "camera file")["frames"]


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

    from .limits import check_view_pixels
    from .threads import in_threads

    check_view_pixels(V, W, H, 1, json_file)  # before the [V,H,W,3] allocation
    targets = np.zeros((V, H, W, 3), np.float32)
    masks = np.ones((V, H, W), np.float32)

    def read_frame(v):  # one frame's target and mask into targets[v], masks[v]; True: no alpha, no mask
        frame, raw = frames[v], raw_frames[v]
        path = frame.get("image_path")
        if path is None:
            raise WarptexError(f"target image not found (frame {v} of {json_file.name})", folder / raw["file_path"])
        original = _image_size(path)
        rgb, alpha = read_target(path, reduce_to=(W, H))
        lacks_alpha = alpha is None and not (isinstance(raw.get("mask_path"), str) and raw["mask_path"])
        if alpha is None:
            rgb = _fit(rgb, H, W, path, "image", original)
        else:
            rgba = _fit(np.concatenate([rgb, alpha[..., None]], axis=-1), H, W, path, "image", original)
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
            if not masks[v].any():
                # the optimizer would refuse the camera later; the file at fault is this one
                what = "mask" if isinstance(mask_name, str) and mask_name else "alpha channel (the mask)"
                raise WarptexError(f"the {what} is 0 at every pixel: nothing of this target counts",
                                   frame.get("mask_path") if what == "mask" else path)
        return lacks_alpha

    # The frames in threads (PNG decoding and the sRGB curve release the GIL): 36 targets of
    # 1024^2 took 4 s one after another. The first bad frame in order is the error raised.
    no_alpha = [v for v, lacks in enumerate(in_threads(read_frame, V)) if lacks]
    if no_alpha:
        # Not an error (a full-frame target is legitimate), but the background then counts as
        # object, which is rarely what a generated RGB image means.
        names = ", ".join(Path(frames[v]["image_path"]).name for v in no_alpha[:3])
        more = f" and {len(no_alpha) - 3} more" if len(no_alpha) > 3 else ""
        warnings.warn(f"{json_file}: target(s) {names}{more} have no alpha channel and no mask_path: every pixel "
                      "of those frames is taken as the object, background included")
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
    from .config import inlier_quantiles, preset
    from .initialization import initial_textures
    from .optimize import optimize
    from .limits import check_view_pixels
    from .outputs import write_outputs
    from .run_folder import OPTIMIZE_OUTPUTS, RunFolder

    # Every input is read and checked before any work; OUT is created only when the results exist.
    folder = RunFolder(args.out, OPTIMIZE_OUTPUTS, force=args.force,
                       inputs=_input_paths(args.asset, args.cameras)).check()
    overrides = {k: v for k, v in dict(steps=args.steps, texture_lr=args.texture_lr,
                                      lr_decay=getattr(args, "lr_decay", None), grid_lr=args.grid_lr,
                                      uncertainty_lr=args.uncertainty_lr, seed=args.seed,
                                      estimator=getattr(args, "estimator", None),
                                      reframe_silhouettes=getattr(args, "reframe", None),
                                      inlier_ceiling=getattr(args, "inlier_ceiling", None),
                                      texture_gradient_blur=getattr(args, "gradient_blur", None),
                                      untrusted_fill=getattr(args, "untrusted_fill", None),
                                      uncertainty_spread=getattr(args, "uncertainty_spread", None),
                                      texture_step_agreement=getattr(args, "step_agreement", None),
                                      texture_step_agreement_until=getattr(args, "step_agreement_until", None),
                                      colour_init=getattr(args, "colour_init", None),
                                      colour_clipped_share=getattr(args, "colour_clipped_share", None)).items()
                 if v is not None}
    if overrides.get("colour_clipped_share") == "none":
        overrides["colour_clipped_share"] = None  # never skip (None above means "not given")
    if getattr(args, "inlier_quantile", None) is not None:
        overrides.update(inlier_quantiles(args.inlier_quantile))
    maps = _parse_maps(args.maps)
    if maps is not None:
        overrides["maps"] = maps
    try:
        config = preset(args.preset, **overrides)
    except ValueError as exc:
        raise WarptexError(str(exc)) from None
    device = resolve_device_arg(args.device)
    cameras, frames = load_cameras(args.cameras)
    check_view_pixels(len(cameras), cameras.width, cameras.height, args.supersample, args.cameras)
    folder.inputs = _input_paths(args.asset, args.cameras, frames)
    folder.check()
    scene = load_asset(args.asset)
    if getattr(args, "texture_size", None):
        from .resample import resample_scene_maps

        scene = resample_scene_maps(scene, args.texture_size)
    targets, masks = read_targets(cameras, frames, args.cameras)
    renderer = make_renderer(scene, args.shader, args.supersample, device, ldr=not getattr(args, "hdr", False),
                             **_engine_args(args))
    have = [n for n in config.maps if renderer.textures.layouts[n].size > 0]
    if not have:
        raise WarptexError(f"the asset has none of the maps to optimize ({', '.join(config.maps)}): "
                           "it has no texture images", None if args.asset == "default" else args.asset)

    method = getattr(args, "init", "asset")
    try:
        start = initial_textures(renderer, cameras, targets, masks, method=method)
        t0 = time.perf_counter()
        result = optimize(renderer, cameras, targets, masks, config=config, textures=start, progress=not args.quiet)
        seconds = time.perf_counter() - t0
    except WarptexError as exc:
        # The optimizer's input errors (e.g. a camera that sees nothing) are about the cameras file.
        if exc.path is None:
            raise WarptexError(exc.problem + _targets_of(exc.problem, frames), args.cameras) from None
        raise
    losses = np.asarray([np.nan if v is None else v for v in result.history.get("loss", [])], np.float64)
    if len(losses) and not np.isfinite(losses[-1]):
        # A loss that overflowed or went NaN moves the textures by garbage: nothing worth writing.
        raise WarptexError(f"the loss is not finite (at step {len(losses) - 1}; finite at "
                           f"{int(np.isfinite(losses).sum())} of {len(losses)} steps): the targets' values or the "
                           "learning rates are out of range", args.cameras)
    stage = folder.stage()
    try:
        write_outputs(stage, scene, renderer, cameras, targets, result, before_textures=start,
                      fill_unseen=getattr(args, "fill_unseen", False), masks=masks, label=args.preset,
                      run_info={"command": ["warptex", *getattr(args, "argv", [])], "asset": args.asset,
                                "seconds": seconds})
        folder.commit({"command": "optimize", "interrupted": bool(result.interrupted),
                       "steps_done": int(result.steps_done)})
    except BaseException:
        folder.abort()
        raise
    out = folder.path
    if result.interrupted:
        print(f"warptex: interrupted after {result.steps_done} of {config.steps} steps: the textures of the "
              f"last finished step are written to {out}/", file=sys.stderr)
        return 130
    filled = sum(result.untrusted_texels.values())
    also = f"; {filled} untrusted texels filled from their trusted neighbours" if filled else ""
    print(f"done: {config.steps} steps{also}; results in {out}/")
    return 0


def _targets_of(problem: str, frames) -> str:
    """' (targets: a.png, b.png)' for the views a 'camera(s) [i, j] ...' message names: the camera
    and its target are at fault together, and the user fixes one of the two files."""
    import re

    found = re.match(r"camera\(s\) \[([\d, ]+)\]", problem)
    if not found:
        return ""
    views = [int(v) for v in found.group(1).split(",") if v.strip()][:5]
    names = [Path(frames[v]["image_path"]).name for v in views if v < len(frames) and frames[v].get("image_path")]
    return f" (targets: {', '.join(names)})" if names else ""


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
