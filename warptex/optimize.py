"""The optimizer (paper Algorithm 1): finite-difference texture gradients through a black-box
engine, per-view uncertainty maps and deformation grids, and the multi-phase schedule.

The engine is reached only through three members (the engine protocol):
    engine.textures                  -> Textures: the asset's current maps (the starting point)
    engine.render(cameras, textures) -> [V*H*W] wp.vec4 array or numpy [V,H,W,4]: linear rgb + coverage
    engine.uv_map(cameras)           -> UVMap: per pixel material id, uv, uv footprint, coverage
Nothing here imports the rasterizer or the shaders.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from .config import OptimizeConfig, Phase
from .errors import WarptexError
from .estimator import FiniteDifferenceEstimator, PixelLoss
from .adam import Adam
from .deformation import DeformationGrids
from .textures import MAP_NAMES, MAP_RANGE, Textures


@dataclass
class OptimizeResult:
    """What `optimize` returns: numpy arrays, ready to save or inspect."""

    textures: Textures
    """The optimized maps (same layout as the input)."""
    uncertainty: np.ndarray
    """[V,H,W] float32 log-variance s = log sigma^2 per view and pixel."""
    grids: np.ndarray
    """[V,g,g,2] float32 deformation-grid offsets in target pixels (dx, dy)."""
    warped_targets: np.ndarray
    """[V,H,W,3] float32 targets warped by the final grids."""
    history: dict = field(default_factory=dict)
    """Per logged step: step, phase, loss, seconds."""
    config: OptimizeConfig | None = None
    steps_done: int = 0
    interrupted: bool = False
    timings: dict = field(default_factory=dict)
    """Seconds spent per stage (render, loss, grid, scatter, adam), synchronized per stage."""


def _as_pixels(array, device, dtype, count: int, what: str):
    """Accept an engine's output as a flat Warp array on `device` (numpy engines are allowed)."""
    if isinstance(array, wp.array):
        if array.device != wp.get_device(device):
            array = array.to(device)
        flat = array if array.dtype == dtype else array.view(dtype)
    else:
        a = np.ascontiguousarray(np.asarray(array, np.float32))
        width = {wp.vec4: 4, wp.vec3: 3, wp.vec2: 2}.get(dtype, 1)
        if dtype == wp.int32:
            a = a.astype(np.int32)
        flat = wp.array(a.reshape(-1, width) if width > 1 else a.reshape(-1), dtype=dtype, device=device)
    if flat.shape[0] != count:
        raise WarptexError(f"the engine's {what} has {flat.shape[0]} pixels, expected {count}")
    return flat


def _check_inputs(cameras, targets, masks):
    targets = np.asarray(targets, np.float32)
    V, H, W = len(cameras), cameras.height, cameras.width
    if targets.ndim != 4 or targets.shape[3] not in (3, 4):
        raise WarptexError(f"targets must be [V,H,W,3|4], got shape {targets.shape}")
    if targets.shape[:3] != (V, H, W):
        raise WarptexError(f"targets are {targets.shape[0]} views of {targets.shape[2]}x{targets.shape[1]}, "
                           f"cameras are {V} views of {W}x{H}")
    if not np.isfinite(targets).all():
        raise WarptexError("targets contain NaN or infinite values")
    m = np.ones((V, H, W), np.float32)
    if targets.shape[3] == 4:
        m *= np.clip(targets[..., 3], 0, 1)
    if masks is not None:
        masks = np.asarray(masks, np.float32)
        if masks.shape != (V, H, W):
            raise WarptexError(f"masks must be [V,H,W] = {(V, H, W)}, got {masks.shape}")
        if not np.isfinite(masks).all():
            raise WarptexError("masks contain NaN or infinite values")
        m *= np.clip(masks, 0, 1)
    return np.ascontiguousarray(targets[..., :3]), m


def optimize(engine, cameras, targets, masks=None, config: OptimizeConfig | None = None,
             textures: Textures | None = None, device: str | None = None, progress: bool = False,
             callback=None) -> OptimizeResult:
    """Optimize the engine's texture maps so that its renders match `targets`.

    engine:   any object with `textures`, `render(cameras, textures)` and `uv_map(cameras)`.
    cameras:  Cameras of V views, H x W.
    targets:  [V,H,W,3] linear float32 (or [V,H,W,4]: alpha is a mask).
    masks:    [V,H,W] float32 in [0,1] or None; pixels outside carry no weight.
    textures: starting maps (default: `engine.textures`).
    callback: called as callback(step, state_dict) after every step (for checkpoints/plots).
    A Ctrl-C during the loop stops it and returns the state of the last finished step
    (`result.interrupted`).
    """
    config = config or OptimizeConfig()
    target_rgb, target_mask = _check_inputs(cameras, targets, masks)
    device = device or getattr(engine, "device", None) or "cpu"
    start = textures if textures is not None else engine.textures
    V, H, W = len(cameras), cameras.height, cameras.width
    P = V * H * W

    uvm = engine.uv_map(cameras)
    coverage = _as_pixels(uvm.coverage, device, wp.float32, P, "coverage")
    cov_np = coverage.numpy().reshape(V, H, W)
    blind = [v for v in range(V) if not (cov_np[v] * target_mask[v]).any()]
    if blind:
        raise WarptexError(f"camera(s) {blind} see nothing of the asset (no covered pixel inside the target mask)")

    names = [n for n in MAP_NAMES if n in config.maps and n in start and start.layouts[n].size > 0]
    unknown = set(config.maps) - set(MAP_NAMES)
    if unknown:
        raise WarptexError(f"unknown map(s) {sorted(unknown)}; maps are {', '.join(MAP_NAMES)}")
    if not names:
        raise WarptexError(f"the asset has none of the maps to optimize ({', '.join(config.maps)})")

    estimator = FiniteDifferenceEstimator(uvm, {n: start.layouts[n] for n in names}, P, device)
    loss = PixelLoss(V, H, W, device)
    grids = DeformationGrids(target_rgb, target_mask, config.grid_size, device)
    params = {n: wp.array(start[n], dtype=wp.float32, device=device) for n in names}
    # Maps that are not optimized still come from the starting textures, not the asset's own.
    fixed = {n: wp.array(start[n], dtype=wp.float32, device=device)
             for n in start.names() if n not in names}
    beta1, beta2 = config.adam_betas
    tex_adam = {n: Adam(params[n], beta1, beta2, config.adam_eps, *MAP_RANGE[n]) for n in names}
    s = wp.zeros(P, dtype=wp.float32, device=device)
    s_adam = Adam(s, beta1, beta2, config.adam_eps)
    grid_adam = Adam(grids.offsets_flat, beta1, beta2, config.adam_eps)
    # Grid rates are in fractions of the image (the paper's units); offsets are in pixels.
    grid_lr_px = config.grid_lr * max(H, W)
    # The smoothness weight is in the same normalized units: offsets in fractions of the image
    # side make sum ||Lap G||^2 scale with 1 / side^2 in pixel units.
    smoothness_px = config.smoothness / float(max(H, W)) ** 2
    base_weights = (wp.vec3(*config.color_weights), 1 if config.ycocg else 0)
    rgb_weights = (wp.vec3(1.0, 1.0, 1.0), 0)

    def color_space(name):
        return base_weights if name == "base_color" else rgb_weights

    grid_space = color_space(names[0]) if "base_color" not in names else base_weights
    timings = {k: 0.0 for k in ("render", "loss", "grid", "scatter", "adam")}
    sync = wp.synchronize_device

    def timed(stage, fn, *a, **k):
        t0 = time.perf_counter()
        out = fn(*a, **k)
        sync(device)
        timings[stage] += time.perf_counter() - t0
        return out

    def render(tex):
        return _as_pixels(engine.render(cameras, {**fixed, **tex}), device, wp.vec4, P, "render")

    # Uncertainty starts at each view's initial mean squared error, so that from the first step
    # pixels worse than their view's average gain variance and better ones lose it.
    image = timed("render", render, params)
    warped, weight = grids.warp(coverage)
    if config.use_uncertainty:
        if config.uncertainty_init is None:
            w, ycc = grid_space
            per_view = loss.mean_squared_error(image, warped, weight, w, ycc)
            s_init = np.log(np.maximum(per_view, 1e-8)).astype(np.float32)
        else:
            s_init = np.full(V, config.uncertainty_init, np.float32)
        s.assign(np.repeat(s_init, H * W))

    phases = config.phases()
    history = {"step": [], "phase": [], "loss": [], "seconds": []}
    t_start = time.perf_counter()
    steps_done, interrupted = 0, False
    bar = None
    if progress:
        from .progress import Progress

        bar = Progress(config.steps, desc="optimize")
        bar.__enter__()
    try:
        for phase in phases:
            for step in range(phase.start, phase.stop):
                frac = step / max(config.steps - 1, 1)
                lr_scale = config.lr_decay + (1 - config.lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
                step_loss = _step(step, phase, config, names, params, image, render, timed, estimator,
                                  loss, grids, coverage, s, s_adam, tex_adam, grid_adam, grid_lr_px,
                                  smoothness_px, color_space, grid_space, lr_scale)
                image = step_loss.pop("image")
                steps_done = step + 1
                if step % config.log_every == 0 or step == config.steps - 1:
                    history["step"].append(step)
                    history["phase"].append(phase.name)
                    history["loss"].append(step_loss["loss"])
                    history["seconds"].append(time.perf_counter() - t_start)
                if bar is not None:
                    bar.update(1, phase=phase.name, loss=step_loss["loss"])
                if callback is not None:
                    callback(step, {"params": params, "uncertainty": s, "grids": grids})
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)

    out = start.copy()
    for n in names:
        out.data[n] = params[n].numpy().copy()
    warped, _ = grids.warp(coverage)
    return OptimizeResult(
        textures=out,
        uncertainty=s.numpy().reshape(V, H, W).copy(),
        grids=grids.offsets_numpy(),
        warped_targets=warped.numpy().reshape(V, H, W, 3).copy(),
        history=history,
        config=config,
        steps_done=steps_done,
        interrupted=interrupted,
        timings=timings,
    )


def _step(step, phase: Phase, config, names, params, image, render, timed, estimator, loss, grids,
          coverage, s, s_adam, tex_adam, grid_adam, grid_lr_px, smoothness_px, color_space, grid_space, lr_scale):
    """One iteration of Algorithm 1: grid update (alignment), then each map in turn."""
    total = None
    if phase.grid:
        w, ycc = grid_space
        timed("grid", grids.gradient, image, s, w, ycc, int(config.use_uncertainty), config.eps_stab,
              config.grid_delta, smoothness_px)
        timed("adam", grid_adam.step, grids.gradient_flat, grid_lr_px)
    warped, weight = grids.warp(coverage)
    if not phase.texture:
        w, ycc = grid_space
        total = timed("loss", loss.evaluate, image, image, None, warped, weight, s, w, ycc,
                      int(config.use_uncertainty), config.eps_stab, config.eps, False)
        return {"loss": total, "image": image}
    for k, name in enumerate(names):
        if k > 0:
            image = timed("render", render, params)
        map_id = MAP_NAMES.index(name)
        plus = estimator.perturbed(name, params[name], config.seed, step, map_id, config.eps, +1.0)
        image_plus = timed("render", render, {**params, name: plus})
        image_minus = None
        if config.central:
            minus = estimator.perturbed(name, params[name], config.seed, step, map_id, config.eps, -1.0)
            image_minus = timed("render", render, {**params, name: minus})
        w, ycc = color_space(name)
        value = timed("loss", loss.evaluate, image, image_plus, image_minus, warped, weight, s, w, ycc,
                      int(config.use_uncertainty), config.eps_stab, config.eps, config.central)
        total = value if total is None else total
        if phase.uncertainty:
            timed("adam", s_adam.step, loss.ds, config.uncertainty_lr)
        grad = timed("scatter", estimator.texture_gradient, name, loss.d, weight, config.seed, step, map_id)
        timed("adam", tex_adam[name].step, grad, config.texture_lr * lr_scale)
    # The maps changed: the next step (and the next map's baseline) needs a fresh render.
    image = timed("render", render, params)
    return {"loss": total, "image": image}
