"""The optimizer (paper Algorithm 1): finite-difference texture gradients through a black-box
engine, per-view uncertainty maps and deformation grids, and the multi-phase schedule.

The engine is reached only through three members (the engine protocol):
    engine.textures                  -> Textures: the asset's current maps (the starting point)
    engine.render(cameras, textures) -> wp.array [V,H,W] of vec4 (or flat), or numpy [V,H,W,4]:
                                        linear rgb + coverage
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
from .colour import ViewColourTransforms
from .colour_overlap import cells_for, overlap_maps, sample_stride, sampled_views
from .cameras import Cameras
from .deformation import DeformationGrids
from .matte import moved_mattes, outline_erosions, shared_erosion
from .reframe import carry_offsets, fit_shift, fit_silhouettes, inverse_maps, reframing_of, select_views
from .silhouettes import Silhouettes, device_node_weights
from .kernels.deformation import move_field
from .kernels.elementwise import alpha_channel, channel_leak, fill_per_view, multiply
from .kernels.loss import pixel_log_variance
from .textures import MAP_NAMES, MAP_RANGE, Textures
from .spread import spread_distrust
from .untrusted import fill_untrusted


@dataclass
class OptimizeResult:
    """What `optimize` returns: numpy arrays, ready to save or inspect.

    `uncertainty`, `grids` and `warped_targets` stay on the device until first read (at 36 x
    1024^2 they are 600 MB, whose copy to pageable host memory took longer than 50 optimization
    steps on an H200); the maps in `textures` are always copied."""

    textures: Textures
    """The optimized maps (same layout as the input)."""
    history: dict = field(default_factory=dict)
    """Per logged step: step, phase, loss, seconds."""
    config: OptimizeConfig | None = None
    steps_done: int = 0
    interrupted: bool = False
    timings: dict = field(default_factory=dict)
    """Seconds spent per stage (render, loss, grid, scatter, adam), synchronized per stage."""
    colour_transforms: np.ndarray | None = None
    """[V,3,4] float32 per-view colour maps [A | c] of the targets (identity where off)."""
    colour_clipped_views: np.ndarray | None = None
    """[V] bool: the views whose last colour refit left their pixels with a clipped channel out
    (OptimizeConfig.colour_clipped_share): views a colour cast clipped."""
    camera_shifts: np.ndarray | None = None
    """[V,2] float32 pixels (x right, y down) by which each target sat off its camera, as far as
    recentre_cameras moved it into the camera (Cameras.reframed's shift); `grids` include it."""
    camera_zooms: np.ndarray | None = None
    """[V] float32 the scale each target was drawn at (1: its camera's), as recentre_cameras
    found it (Cameras.reframed's zoom)."""
    camera_rolls: np.ndarray | None = None
    """[V] float32 radians each target was turned by in its image plane (clockwise on screen), as
    recentre_cameras found it (Cameras.reframed's roll)."""
    untrusted_masks: dict = field(default_factory=dict)
    """With `untrusted_fill`: per map it looked at, per material with any filled, bool [Ht, Wt] of
    the seen texels it filled at the end (warptex/untrusted.py); {} where it did not run."""
    matte_erosions: np.ndarray | None = None
    """[V] float32 pixels by which the targets' mattes were found eroded (negative) or dilated
    against the rendered silhouettes, shared by the views of a batch (warptex/matte.py): the
    grids' coarse outline comparison cut the rendering (eroded) or the targets (dilated) to
    match, and their finest level kept the masked comparison. 0: none found."""
    _device_state: object = field(default=None, repr=False)
    _arrays: dict | None = field(default=None, repr=False)

    def _fetch(self, name):
        if self._arrays is None:
            self._arrays = self._device_state()
            self._device_state = None  # the device buffers can go
        return self._arrays[name]

    @property
    def uncertainty(self) -> np.ndarray:
        """[V,H,W] float32 log-variance s = log sigma^2 per view and pixel."""
        return self._fetch("uncertainty")

    @property
    def grids(self) -> np.ndarray:
        """[V,g,g,2] float32 deformation-grid offsets in target pixels (dx, dy)."""
        return self._fetch("grids")

    @property
    def warped_targets(self) -> np.ndarray:
        """[V,H,W,3] float32 targets warped by the final grids."""
        return self._fetch("warped_targets")

    @property
    def untrusted_texels(self) -> dict:
        """Per map `untrusted_fill` looked at, how many texels it filled ({} where it did not run)."""
        return {name: int(sum(m.sum() for m in per_material.values()))
                for name, per_material in self.untrusted_masks.items()}


def _as_pixels(array, device, dtype, count: int, what: str):
    """Accept an engine's output as a flat Warp array on `device` (numpy engines are allowed)."""
    if isinstance(array, wp.array):
        if array.ndim > 1:
            array = array.flatten()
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


def _render_coverage(frame, device, count: int) -> wp.array:
    """[count] float32 on the device: the 4th channel (coverage) of an engine's render, one launch
    for a frame on the device; a numpy frame (an engine that reads back, OpenGL) gives up its
    alpha to be uploaded, so that the silhouettes are summed where the mattes are (Silhouettes)."""
    if isinstance(frame, wp.array):
        frame = _as_pixels(frame, device, wp.vec4, count, "render")
        alpha = wp.empty(count, dtype=float, device=device)
        wp.launch(alpha_channel, dim=count, device=device, inputs=[frame], outputs=[alpha])
        return alpha
    a = np.asarray(frame, np.float32)
    if a.size != 4 * count:
        raise WarptexError(f"the engine's render has {a.size // 4} pixels, expected {count}")
    return wp.array(np.ascontiguousarray(a.reshape(count, 4)[:, 3]), dtype=float, device=device)


def _check_inputs(cameras, targets, masks):
    """Shapes only; the values (NaN / inf, mask range) are checked on the device after the
    upload (DeformationGrids), which is much cheaper than host passes at 36 x 1024^2.
    Returns (targets [V,H,W,3|4] float32; masks [V,H,W] float32 or None; what a bad mask value
    would be in: the targets' alpha, the masks, or either)."""
    targets = np.asarray(targets)
    if targets.dtype != np.float32:
        targets = targets.astype(np.float32)
    V, H, W = len(cameras), cameras.height, cameras.width
    if targets.ndim != 4 or targets.shape[3] not in (3, 4):
        raise WarptexError(f"targets must be [V,H,W,3|4], got shape {targets.shape}")
    if targets.shape[:3] != (V, H, W):
        raise WarptexError(f"targets are {targets.shape[0]} views of {targets.shape[2]}x{targets.shape[1]}, "
                           f"cameras are {V} views of {W}x{H}")
    what = "targets" if targets.shape[3] == 4 else "masks"
    if masks is not None:
        masks = np.asarray(masks, np.float32)
        if masks.shape != (V, H, W):
            raise WarptexError(f"masks must be [V,H,W] = {(V, H, W)}, got {masks.shape}")
        if targets.shape[3] == 4:
            what = "targets or masks"
    return targets, masks, what


class _ViewBatch:
    """The per-view state of one batch of views rendered together: the uv map, the uncertainty
    maps and grids with their Adam states, the loss buffers, and the batch's last render."""

    def __init__(self, engine, cameras, index, target_images, target_masks, mask_name, config, layouts, device):
        self.cameras = cameras
        self.index = index  # the batch's views, in the caller's numbering
        V, H, W = len(cameras), cameras.height, cameras.width
        self.P = V * H * W
        self.grids = DeformationGrids(target_images, target_masks, config.grid_nodes(H, W), device)
        bad_target, bad_mask = (int(x) for x in self.grids.nonfinite.numpy())
        if bad_target:
            raise WarptexError(f"targets contain NaN or infinite values ({bad_target} of them)")
        if bad_mask:
            raise WarptexError(f"{mask_name} contain NaN or infinite values ({bad_mask} of them)")
        self.caller_cameras = cameras  # reframing moves self.cameras; results go back to these
        self.matte_erosion = 0.0
        mattes = None
        outlines = config.reframe_silhouettes != "off" or config.grid_solver == "gauss_newton"
        if config.use_deformation and self.grids.has_silhouette and outlines:
            # Summed on the device: at 36 x 1024^2 a full-size matte or coverage read back and
            # passed over on the host cost 0.1-0.3 s, about a dozen times in a run's setup.
            mattes = Silhouettes.of_device(self.grids.mask, V, H, W)
            # A mask of the whole frame (an RGB target without alpha) has no outline to align on.
            if not bool((mattes.background >= OUTLINE_MIN_BACKGROUND).all()):
                self.grids.has_silhouette, mattes = False, None
        seen = {}  # the last cameras' silhouettes: one summary where nothing moves

        def coverage_of(c):
            # A candidate's coverage is its render's alpha, which is the uv map's coverage in both
            # engines (tests/test_engines.py): a render is the cheaper pass where an engine's uv
            # map is a readback of several attachments (OpenGL at 36 x 1024^2: 0.5 against 4.8 s).
            if seen.get("cameras") is not c:
                seen.update(cameras=c, coverage=Silhouettes.of_device(_render_coverage(engine.render(c), device, self.P),
                                                                      V, H, W, self.grids.mask))
            return seen["coverage"]

        if mattes is not None and config.reframe_silhouettes != "off":
            cameras = self.cameras = fit_silhouettes(coverage_of, cameras, mattes,
                                                     config.reframe_silhouettes == "similarity")
        uvm = engine.uv_map(cameras)
        self.coverage = _as_pixels(uvm.coverage, device, wp.float32, self.P, "coverage")
        if mattes is not None and config.grid_solver == "gauss_newton" and (config.grid_outline_blur > 0 or config.grid_coarse_blur > 0):
            covered = seen["coverage"] if seen.get("cameras") is cameras else \
                Silhouettes.of_device(self.coverage, V, H, W, self.grids.mask)
            if (covered.mismatch > 0).any():  # matching silhouettes: nothing to measure
                self.matte_erosion = shared_erosion(outline_erosions(covered, mattes))
                # The coarse levels then compare outlines cut alike; the finest level keeps the
                # masked comparison (DeformationGrids.fine_outline).
                self._outline_mattes(device)
        self.estimator = FiniteDifferenceEstimator(uvm, layouts, self.P, device, estimator=config.estimator)
        self.loss = PixelLoss(V, H, W, device)
        # Identity grids: the weight is coverage x mask; only its V per-view sums come back.
        _, weight = self.grids.warp(self.coverage)
        _, seen = self.loss.view_sums(weight)
        blind = [int(index[v]) for v in range(V) if not seen[v] > 0]
        if blind:
            raise WarptexError(f"camera(s) {blind} see nothing of the asset (no covered pixel inside the target mask)")
        beta1, beta2 = config.adam_betas
        self.s = wp.zeros(self.P, dtype=wp.float32, device=device)
        self.s_adam = Adam(self.s, beta1, beta2, config.adam_eps)
        self.grid_adam = Adam(self.grids.offsets_flat, beta1, beta2, config.adam_eps)
        if config.colour_correction and V > 1:
            self.grids.colour = ViewColourTransforms(V, H * W, device, config.colour_shrinkage,
                                                     config.colour_offset, config.colour_cross_shrinkage,
                                                     config.colour_min_cross_gain, config.colour_min_hue_gain)
            if config.colour_init == "overlap":
                # The maps start from the views' overlap (colour_overlap.py), on the host, from every
                # stride-th pixel: the strided views are copied on the device and only they come back.
                stride = sample_stride(H, W)

                def host(a, *shape):
                    return sampled_views(a, V, H, W, stride, *shape)

                material = host(uvm.material)
                valid = (host(self.coverage) > 0.5) & (host(self.grids.mask) > 0.5)
                Hs, Ws = -(-H // stride), -(-W // stride)
                self.grids.colour.start_from(overlap_maps(host(uvm.uv, 2), material, valid, host(self.grids.target, 3),
                                                          int(material.max()) + 1, cells_for(Hs, Ws),
                                                          config.colour_init_max_chroma))
            # The warped target above was cached before there were maps: without this the first
            # steps, and the uncertainty's start, saw the uncast targets until the first refit
            # (colour_start), and a cast view pulled the texture toward its cast (session 33).
            self.grids.mark_dirty()
        self.image = None

    def _outline_mattes(self, device) -> None:
        """Cut the outline comparison's images so that their edges match despite the targets'
        shared erosion (warptex/matte.py): an eroded target (its colours premultiplied by the
        eroded alpha: the edge is gone from them too) is met by the rendering cut by its coverage
        eroded alike; a dilated one has its ring of background cut away by its matte moved back."""
        H, W = self.cameras.height, self.cameras.width
        if self.matte_erosion < 0:
            self.grids.set_outline_mattes(None, moved_mattes(self.coverage, self.matte_erosion, H, W, device))
        elif self.matte_erosion > 0:
            self.grids.set_outline_mattes(moved_mattes(self.grids.mask, -self.matte_erosion, H, W, device), None)

    def recentre(self, engine, layouts, device) -> bool:
        """Move the mean grid offset of each view that is off as a whole (its grid nearly one
        shift) into its camera (config.recentre_cameras, warptex/reframe.py); True if any camera
        moved."""
        V, H, W = len(self.cameras), self.cameras.height, self.cameras.width
        weights = device_node_weights(self.coverage, V, H, W, self.grids.g)
        # Gated relative to all the camera would carry: a view recentred before takes its residual too.
        proposal, size, spread, carried = fit_shift(self.cameras, self.caller_cameras, self.grids.offsets_numpy(), weights)
        move = (size >= RECENTRE_MIN_PX) & (spread <= RECENTRE_MAX_SPREAD * carried)
        if not move.any():
            return False
        self.move_cameras(engine, select_views(move, proposal, self.cameras), layouts, device)
        return True

    def move_cameras(self, engine, cameras, layouts, device, estimator: bool = True) -> None:
        """Render the views through `cameras` (the same centres, reframed) and take the motion
        out of the grids and the uncertainty maps: the pair (camera, grid) aligns the target as
        before, but the part the camera carries is rendered sharp instead of resampled from the
        target. The uv map (and with `estimator` the estimator built on it) follows the new
        cameras."""
        H, W = self.cameras.height, self.cameras.width
        m = self.cameras.image_map(cameras)
        m[_same_views(self.cameras, cameras)] = np.eye(2, 3)  # exactly: those views keep their state bit for bit
        self.cameras = cameras
        self.grids.assign_offsets(carry_offsets(self.grids.offsets_numpy(), m, H, W))
        # The uncertainty belongs to the content at a pixel, which moved with the rendering.
        back = inverse_maps(m).astype(np.float32)
        moved = wp.empty_like(self.s)
        wp.launch(move_field, dim=self.P, device=device,
                  inputs=[self.s, wp.array(np.ascontiguousarray(back[:, :, :2]), dtype=wp.mat22, device=device),
                          wp.array(np.ascontiguousarray(back[:, :, 2]), dtype=wp.vec2, device=device), H, W],
                  outputs=[moved])
        wp.copy(self.s, moved)  # in place: the uncertainty's Adam holds this array
        uvm = engine.uv_map(self.cameras)
        self.coverage = _as_pixels(uvm.coverage, device, wp.float32, self.P, "coverage")
        self._outline_mattes(device)  # the rendered outline moved with the cameras
        self.grids.mark_dirty()
        if estimator:
            response = self.estimator.channel_response
            kind = "sampled" if self.estimator.sampled else "texel"
            self.estimator = FiniteDifferenceEstimator(uvm, layouts, self.P, device, estimator=kind)
            self.estimator.channel_response = dict(response)


def _same_views(a: Cameras, b: Cameras) -> np.ndarray:
    """[V] bool: the views whose cameras are identical."""
    same = np.all(a.camera_to_world == b.camera_to_world, axis=(1, 2))
    for name in ("fx", "fy", "cx", "cy"):
        same &= getattr(a, name) == getattr(b, name)
    return same


def optimize(engine, cameras, targets, masks=None, config: OptimizeConfig | None = None,
             textures: Textures | None = None, device: str | None = None, progress: bool = False,
             callback=None, profile: bool = False) -> OptimizeResult:
    """Optimize the engine's texture maps so that its renders match `targets`.

    engine:   any object with `textures`, `render(cameras, textures)` and `uv_map(cameras)`.
    cameras:  Cameras of V views, H x W.
    targets:  [V,H,W,3] linear float32 (or [V,H,W,4]: alpha is a mask).
    masks:    [V,H,W] float32 in [0,1] or None; pixels outside carry no weight.
    textures: starting maps (default: `engine.textures`).
    callback: called as callback(step, state_dict) after every step (for checkpoints/plots).
    profile:  synchronize after every stage to fill `result.timings` (costs a little on a GPU).
    A Ctrl-C during the loop stops it and returns the state of the last finished step
    (`result.interrupted`).

    With `config.views_per_step = k < V` the views are shuffled once (seeded) into batches of k
    that take turns, one batch per step; each batch keeps its own uncertainty maps and grids.
    """
    config = config or OptimizeConfig()
    target_images, target_masks, mask_name = _check_inputs(cameras, targets, masks)
    device = device or getattr(engine, "device", None) or "cpu"
    start = textures if textures is not None else engine.textures
    V, H, W = len(cameras), cameras.height, cameras.width

    names = [n for n in MAP_NAMES if n in config.maps and n in start and start.layouts[n].size > 0]
    unknown = set(config.maps) - set(MAP_NAMES)
    if unknown:
        raise WarptexError(f"unknown map(s) {sorted(unknown)}; maps are {', '.join(MAP_NAMES)}")
    if not names:
        raise WarptexError(f"the asset has none of the maps to optimize ({', '.join(config.maps)})")

    k = V if not config.views_per_step else max(1, min(int(config.views_per_step), V))
    order = np.arange(V) if k == V else np.random.default_rng(config.seed).permutation(V)
    groups = [np.sort(order[i:i + k]) for i in range(0, V, k)]
    layouts = {n: start.layouts[n] for n in names}
    batches = [_ViewBatch(engine, cameras, g, target_images, target_masks, mask_name, config, layouts, device)
               if len(g) == V else
               _ViewBatch(engine, cameras[g], g, target_images[g], None if target_masks is None else target_masks[g],
                          mask_name, config, layouts, device)
               for g in groups]

    params = {n: wp.array(start[n], dtype=wp.float32, device=device) for n in names}
    # Maps that are not optimized still come from the starting textures, not the asset's own;
    # those equal to the asset's are left to the engine, which then never re-uploads them.
    own = getattr(engine, "textures", None)
    fixed = {n: wp.array(start[n], dtype=wp.float32, device=device)
             for n in start.names() if n not in names
             and not (own is not None and n in own and np.array_equal(own[n], start[n]))}
    beta1, beta2 = config.adam_betas
    tex_adam = {n: Adam(params[n], beta1, beta2, config.adam_eps, *MAP_RANGE[n]) for n in names}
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
        if not profile:
            return fn(*a, **k)
        t0 = time.perf_counter()
        out = fn(*a, **k)
        sync(device)
        timings[stage] += time.perf_counter() - t0
        return out

    def renderer_for(batch):
        def render(tex):
            return _as_pixels(engine.render(batch.cameras, {**fixed, **tex}), device, wp.vec4, batch.P, "render")
        return render

    # The uncertainty starts from the first render's errors (config.uncertainty_start), so that
    # from the first step pixels worse than their view's typical error have less weight.
    uncertainty_start = resolve_uncertainty_start(config.uncertainty_start, start, names)
    for batch in batches:
        batch.image = timed("render", renderer_for(batch), params)
        if not config.use_uncertainty:
            continue
        warped, weight = batch.grids.warp(batch.coverage)
        if config.uncertainty_init is None and uncertainty_start == "pixel":
            # The floor is the view's inlier level, measured like the inlier weights' reference.
            floor_level = np.exp(batch.loss.log_medians(batch.image, warped, weight, *grid_space, 1.0, None,
                                                        config.inlier_quantile, config.inlier_ceiling))
            floor = wp.array((config.uncertainty_floor * floor_level).astype(np.float32), dtype=float, device=device)
            wp.launch(pixel_log_variance, dim=batch.P, device=device,
                      inputs=[batch.image, warped, *grid_space, floor, H * W], outputs=[batch.s])
            continue
        if config.uncertainty_init is None:
            per_view = batch.loss.mean_squared_error(batch.image, warped, weight, *grid_space)
            s_init = np.log(np.maximum(per_view, 1e-8)).astype(np.float32)
        else:
            s_init = np.full(len(batch.index), config.uncertainty_init, np.float32)
        wp.launch(fill_per_view, dim=batch.P, device=device,
                  inputs=[wp.array(s_init, dtype=float, device=device), H * W], outputs=[batch.s])

    if config.estimator == "sampled":
        separate = _probe_channels(batches[0], names, params, renderer_for(batches[0]), device)
        for batch in batches:
            for n in names:
                batch.estimator.channel_response[n] = 1 if separate[n] else 2
    phases = config.phases()
    recentre_steps = {int(round(f * config.steps)) for f in config.recentre_cameras} if config.use_deformation else set()
    history = {"step": [], "phase": [], "loss": [], "objective": [], "seconds": []}
    t_start = time.perf_counter()
    steps_done, interrupted = 0, False
    bar = None
    if progress:
        from .progress import Progress

        bar = Progress(config.steps, desc="optimize")
        bar.__enter__()
    untrusted_masks, frozen = {}, None
    fill_on = (config.use_uncertainty and config.inlier_threshold > 0 and config.untrusted_fill > 0)
    spread_on = config.use_uncertainty and config.uncertainty_spread > 0
    fill_step = int(round(config.untrusted_at * config.steps)) if fill_on and config.untrusted_at < 1.0 else None

    def render_now(batch):
        # One batch: its image is the render of the maps as they are (every step ends with it,
        # and recentring re-renders it), so the fill need not hold a second frame batch (0.6 GB
        # at 36 x 1024^2) at its peak. With several, each batch was rendered before the others'
        # steps moved the maps.
        if len(batches) == 1 and batch.image is not None:
            return batch.image
        return renderer_for(batch)(params)

    def fill_now():
        # Before the cameras move back: the uncertainty and the uv maps are the current cameras'.
        timings.setdefault("untrusted", 0.0)
        # The grid step's buffers (its band sums, the blurred target) are rebuilt, the same, at
        # the next grid step: freed, they stay out of the fill's moment (17 B a pixel at 36 x 1024^2).
        for b in batches:
            b.grids.release_scratch()
        return timed("untrusted", fill_untrusted, batches, params, layouts, names, config, H, W,
                     render_now, rgb_weights, tex_adam)

    try:
        for phase in phases:
            if not phase.grid:
                for b in batches:
                    b.grids.release_scratch()  # keeps the texture phases' peak memory lower
            for step in range(phase.start, phase.stop):
                if step in recentre_steps:
                    for b in batches:
                        if b.recentre(engine, layouts, device) and len(batches) == 1:
                            b.image = timed("render", renderer_for(b), params)
                if step == fill_step and steps_done > 0:
                    # Filled before the end, the texels the fill took stay where it put them for
                    # the rest of the run (their steps are zeroed) while the trusted ones refit
                    # the pixels they share with them; the fill after the last step then takes
                    # what has become untrusted since and refills the held texels from the refit
                    # ones around them.
                    untrusted_masks = fill_now()
                    frozen = _frozen_texels(untrusted_masks, layouts, tex_adam, device)
                    if len(batches) == 1:  # with several, each step renders its batch afresh
                        batches[0].image = timed("render", renderer_for(batches[0]), params)
                batch = batches[step % len(batches)]
                render = renderer_for(batch)
                if len(batches) > 1:  # the maps moved since this batch's last render
                    batch.image = timed("render", render, params)
                frac = step / max(config.steps - 1, 1)
                lr_scale = config.lr_decay + (1 - config.lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
                batch.loss.want_value = step % config.log_every == 0 or step == config.steps - 1
                if phase.grid and config.grid_solver == "gauss_newton":
                    level = _grid_level(config, phase, step)
                    batch.grids.resample(_level_size(config, level, H, W))
                if phase.texture and (step - phase.start) % config.colour_every == 0:
                    if config.use_uncertainty and config.inlier_threshold > 0:
                        warped_now, weight_now = batch.grids.warp(batch.coverage)
                        batch.loss.set_reference(batch.image, warped_now, weight_now, *grid_space,
                                                 config.inlier_threshold, batch.s, config.inlier_quantile,
                                                 config.inlier_ceiling)
                    if batch.grids.colour is not None and step >= config.colour_start * config.steps:
                        # The colour fit is robust (Cauchy weights, scale from the view's median
                        # residual), so the boxes a view hallucinates do not bend its map.
                        warped_now, weight_now = batch.grids.warp(batch.coverage)
                        scale = batch.loss.log_medians(batch.image, warped_now, weight_now, *rgb_weights,
                                                       config.colour_robust_scale, None, config.colour_robust_quantile,
                                                       config.inlier_ceiling)
                        batch.grids.colour.refit(warped_now, batch.image, weight_now, batch.s, scale,
                                                 config.use_uncertainty, _colour_prior(config, step),
                                                 batch.grids.clipped, config.colour_clipped_share)
                        batch.grids.mark_dirty()
                image, batch.image = batch.image, None  # the step's baseline, dropped after it
                step_loss = _step(step, phase, config, names, params, image, render, timed, batch.estimator,
                                  batch.loss, batch.grids, batch.coverage, batch.s, batch.s_adam, tex_adam,
                                  batch.grid_adam, grid_lr_px, smoothness_px, color_space, grid_space, lr_scale,
                                  frozen)
                batch.image = step_loss.pop("image")
                # The step's baseline is stale now. A call's arguments stay referenced by the
                # caller until it returns, so this name had kept a second frame batch alive
                # between steps and through the untrusted fill (600 MB at 36 x 1024^2).
                image = None
                if spread_on and step < config.uncertainty_spread_until * config.steps:
                    timed("loss", spread_distrust, batch.s, batch.estimator.uv_map.material, H, W,
                          config.uncertainty_spread)
                steps_done = step + 1
                if batch.loss.want_value:
                    # `loss`: mean squared RGB error against the warped target (comparable between
                    # presets, always positive); `objective`: the robust loss being minimized.
                    warped_now, weight_now = batch.grids.warp(batch.coverage)
                    error = batch.loss.mean_squared_error(batch.image, warped_now, weight_now, *rgb_weights)
                    history["step"].append(step)
                    history["phase"].append(phase.name)
                    history["loss"].append(float(np.average(error)))
                    history["objective"].append(step_loss["loss"])
                    history["seconds"].append(time.perf_counter() - t_start)
                if bar is not None:
                    shown = {"loss": history["loss"][-1]} if batch.loss.want_value else {}
                    bar.update(1, phase=phase.name, **shown)
                if callback is not None:
                    callback(step, {"params": params, "uncertainty": batch.s, "grids": batch.grids})
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)

    if fill_on and not interrupted and steps_done > 0:
        again = fill_now()
        for name, per_material in again.items():  # after a fill before the end: both fills' texels
            untrusted_masks.setdefault(name, {})
            for m, done in per_material.items():
                before = untrusted_masks[name].get(m)
                untrusted_masks[name][m] = done if before is None else (done | before)
    out = start.copy()
    for n in names:
        out.data[n] = params[n].numpy().copy()
    g = config.grid_nodes(H, W)
    # Only the arrays the result needs stay referenced (not the batches' other buffers).
    for batch in batches:  # a run stopped early (or a coarse-to-fine schedule) may end on a coarser grid
        batch.grids.resample(g)
    camera_shifts, camera_zooms, camera_rolls = np.zeros((V, 2), np.float32), np.ones(V, np.float32), np.zeros(V, np.float32)
    matte_erosions = np.zeros(V, np.float32)
    for batch in batches:
        matte_erosions[batch.index] = batch.matte_erosion
    for batch in batches:  # grids, uncertainty and warped targets in the caller's cameras again
        if batch.cameras is not batch.caller_cameras:
            shift, zoom, roll = reframing_of(batch.caller_cameras, batch.cameras)
            camera_shifts[batch.index], camera_zooms[batch.index], camera_rolls[batch.index] = shift, zoom, roll
            batch.move_cameras(engine, batch.caller_cameras, layouts, device, estimator=False)
    kept = [(batch.index, batch.s, batch.grids.offsets_flat, batch.grids.warp(batch.coverage)[0]) for batch in batches]
    colour = np.repeat(np.eye(3, 4, dtype=np.float32)[None], V, 0)
    colour_clipped = np.zeros(V, bool)
    for batch in batches:
        if batch.grids.colour is not None:
            colour[batch.index] = batch.grids.colour.numpy()
            colour_clipped[batch.index] = batch.grids.colour.skipped

    def device_state():
        arrays = {"uncertainty": np.zeros((V, H, W), np.float32), "grids": np.zeros((V, g, g, 2), np.float32),
                  "warped_targets": np.zeros((V, H, W, 3), np.float32)}
        for index, s, offsets, warped in kept:
            arrays["uncertainty"][index] = s.numpy().reshape(-1, H, W)
            arrays["grids"][index] = offsets.numpy().reshape(-1, g, g, 2)
            arrays["warped_targets"][index] = warped.numpy().reshape(-1, H, W, 3)
        return arrays

    return OptimizeResult(
        textures=out,
        history=history,
        config=config,
        steps_done=steps_done,
        interrupted=interrupted,
        timings=timings,
        colour_transforms=colour,
        colour_clipped_views=colour_clipped,
        camera_shifts=camera_shifts,
        camera_zooms=camera_zooms,
        camera_rolls=camera_rolls,
        matte_erosions=matte_erosions,
        untrusted_masks=untrusted_masks,
        _device_state=device_state,
    )


OUTLINE_MIN_BACKGROUND = 0.01
"""A view's mask is a silhouette (the grids align on its outline, the cameras are reframed on it)
only where at least this fraction of its pixels is background (mask below 0.5)."""

RECENTRE_MIN_PX = 1e-3
"""A view's mean grid offset below this (pixels) leaves its camera where it is (aligned targets:
the grids are exactly 0 there, and the run stays bit for bit what it was)."""
RECENTRE_MAX_SPREAD = 0.5
"""A view's camera takes its mean offset only where the grid varies about that mean by at most
this fraction of the camera's whole shift (RMS over the view's pixels): a view off as a whole.
At the first recentring (quick size) rigid shifts measured 0.02-0.09, the benchmark's elastic
warps 0.64-6.1. On those warps (resampled from the clean render, so they keep its sampling
phase) moving the cameras by their mean cost Spot 1.4-1.6 dB, and so did moving them by any
amount in either direction (docs/results/session9/experiments/README.md)."""
PROBE_STEP = 0.05
"""The probe's uniform step on channel 0 (texture units): large enough that float rounding of
the renders (1e-7 of their values) stays far below the leak threshold."""
PROBE_LEAK = 1e-3
"""Largest response of channels 1, 2 to channel 0, relative to channel 0's own, for which a
map's channels are taken as separate."""


def resolve_uncertainty_start(mode: str, start, names) -> str:
    """"pixel" or "view" for OptimizeConfig.uncertainty_start: "auto" is "view" where every map
    to optimize starts flat (each channel one value on every texel), since how near a pixel is to
    a flat colour says nothing about whether to trust it, and "pixel" otherwise."""
    if mode != "auto":
        return mode
    for name in names:
        texels = np.asarray(start[name]).reshape(-1, start.layouts[name].channels)
        if texels.size and np.ptp(texels, axis=0).max() > 1e-6:
            return "pixel"
    return "view"


def _probe_channels(batch, names, params, render, device) -> dict:
    """Per map, whether its channels stay separate in the engine (channel c of the map moves only
    channel c of the pixels), measured through the black box: one render with channel 0 of the
    whole map raised by PROBE_STEP. Separate 3-channel maps get per-channel responses in the
    sampled estimator (exact); the others summed ones (unbiased)."""
    _, weight = batch.grids.warp(batch.coverage)
    out = {}
    for name in names:
        if batch.estimator.maps[name].channels != 3:
            out[name] = False
            continue
        probe = params[name].numpy().copy()
        probe[0::3] += PROBE_STEP  # channels interleaved (MapLayout)
        image_plus = render({**params, name: wp.array(probe, dtype=wp.float32, device=device)})
        leak = wp.zeros(2, dtype=float, device=device)
        wp.launch(channel_leak, dim=batch.P, device=device, inputs=[batch.image, image_plus, weight], outputs=[leak])
        own, other = (float(x) for x in leak.numpy())
        out[name] = other <= PROBE_LEAK * own
    return out


def _colour_prior(config, step: int) -> float:
    """The colour maps' pull toward their start at this refit (OptimizeConfig.colour_prior):
    `colour_prior` at the first refit (colour_start), falling linearly to 0 at colour_prior_end;
    0 from the identity start."""
    if config.colour_init != "overlap" or config.colour_prior <= 0:
        return 0.0
    first = config.colour_start
    span = max(config.colour_prior_end - first, 1e-9)
    return config.colour_prior * max(0.0, 1.0 - (step / config.steps - first) / span)


def _grid_level(config, phase: Phase, step: int) -> int:
    """Coarse-to-fine level (0 = coarsest) of a grid step: the phase's steps split evenly."""
    if config.grid_levels <= 1:
        return 0
    if phase.name == "refinement":  # after the alignment: the finest level
        return config.grid_levels - 1
    frac = (step - phase.start) / max(phase.stop - phase.start, 1)
    return min(int(frac * config.grid_levels), config.grid_levels - 1)


def _level_size(config, level: int, height: int, width: int) -> int:
    """Nodes per side at a level: the grid size halved per level below the finest, at least 2."""
    return max(2, config.grid_nodes(height, width) >> (config.grid_levels - 1 - level))


def _fading(start: float, until: float, config, step, below: float) -> float:
    """`start` at step 0, falling linearly to 0 at `until` of the steps; under `below` it is 0
    (no blur, no scaling: the work is skipped)."""
    frac = step / max(config.steps - 1, 1)
    value = start * max(0.0, 1.0 - frac / until)
    return value if value >= below else 0.0


def _gradient_blur(config, step) -> float:
    """Width in texels of the texture gradient's blur at `step` (config.texture_gradient_blur);
    below a tenth of a texel the blur is no blur."""
    return _fading(config.texture_gradient_blur, config.texture_gradient_blur_until, config, step, 0.1)


def _step_agreement(config, step) -> float:
    """The power of the agreement scaling of the texture steps at `step`
    (config.texture_step_agreement); below 0.01 it is no scaling."""
    return _fading(config.texture_step_agreement, config.texture_step_agreement_until, config, step, 0.01)


def _frozen_texels(masks: dict, layouts: dict, tex_adam: dict, device) -> dict:
    """name -> float [n] wp.array in MapLayout order, 0 on the elements of the texels in `masks`
    (untrusted.fill_untrusted's), 1 elsewhere; the frozen elements' first moments are zeroed, so
    that with their gradient zeroed they take no step."""
    keep = {}
    for name, per_material in masks.items():
        if not per_material:
            continue
        layout = layouts[name]
        k = np.ones(tex_adam[name].param.shape[0], np.float32)
        C = layout.channels
        for m, done in per_material.items():
            o = int(layout.offsets[m])
            k[o: o + done.size * C] = np.repeat(~done.reshape(-1), C).astype(np.float32)
        keep[name] = wp.array(k, dtype=float, device=device)
        wp.launch(multiply, dim=k.shape[0], device=device, inputs=[tex_adam[name].m, keep[name]],
                  outputs=[tex_adam[name].m])
    return keep


def _step(step, phase: Phase, config, names, params, image, render, timed, estimator, loss, grids,
          coverage, s, s_adam, tex_adam, grid_adam, grid_lr_px, smoothness_px, color_space, grid_space, lr_scale,
          frozen=None):
    """One iteration of Algorithm 1: grid update (alignment), then each map in turn. `frozen`:
    name -> 0 / 1 per element (_frozen_texels), the texture gradient's mask."""
    total = None
    if phase.grid:
        w, ycc = grid_space
        if config.grid_solver == "adam":
            timed("grid", grids.gradient, image, s, w, ycc, int(config.use_uncertainty), config.eps_stab,
                  config.grid_delta, smoothness_px)
            timed("adam", grid_adam.step, grids.gradient_flat, grid_lr_px)
        else:
            # Coarser levels look further: the FD baseline and the step grow with the node spacing.
            widen = 2.0 ** (config.grid_levels - 1 - _grid_level(config, phase, step))
            delta = min(config.grid_delta * widen, max(config.grid_delta, 0.02 * max(grids.H, grids.W)))
            # Only the alignment phase aligns blurred images: it starts from the warm-up's texture.
            # A joint phase aligns from the flat start, whose albedo the blurred outline then
            # "explained" by shifts (Suzanne, clean targets, `deformation`: 104.64 -> 65.84 dB).
            blur = config.grid_coarse_blur * delta if widen > 1 and phase.name == "alignment" else 0.0
            # Blurred, a hallucinated region is a wide blob a shift explains a part of: the
            # coarse levels ask a shift to explain more before a node moves.
            min_explained = config.grid_min_explained
            if blur > 0:
                min_explained = max(min_explained, config.grid_coarse_min_explained)
            elif widen == 1 and phase.name in ("alignment", "refinement") and grids.fine_outline:
                # The finest level compares the images over black too: the outline keeps
                # anchoring the warp where the texture alone would let it slide with the texture.
                blur = config.grid_outline_blur
            timed("grid", grids.gauss_newton_step, image, s, w, ycc,
                  int(config.use_uncertainty and config.grid_uncertainty), config.eps_stab,
                  delta, config.grid_smoothing, config.grid_damping, min_explained,
                  config.grid_max_step * widen, config.grid_decay, config.grid_noise_floor,
                  config.grid_gain, blur)
    warped, weight = grids.warp(coverage)
    if not phase.texture:
        # Alignment changes no map: the loss is evaluated only on logged steps, for the history.
        if loss.want_value:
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
        # The uncertainty's Adam step runs inside the loss pass (s is read there anyway).
        channels = estimator.channel_response[name]
        value = timed("loss", loss.evaluate, image, image_plus, image_minus, warped, weight, s, w, ycc,
                      int(config.use_uncertainty), config.eps_stab, config.eps, config.central,
                      s_adam if phase.uncertainty else None, config.uncertainty_lr, channels,
                      grids.censoring() if config.censor_clipped else None)
        total = value if total is None else total
        power = _step_agreement(config, step) if estimator.sampled else 0.0
        grad = timed("scatter", estimator.texture_gradient, name, loss.d3 if channels else loss.d, weight,
                     config.seed, step, map_id, power > 0)
        raw = grad  # the agreement is the unblurred evidence's
        sigma = _gradient_blur(config, step)
        if sigma > 0:
            grad = timed("scatter", estimator.smooth_gradient, name, grad, sigma)
        if frozen is not None and name in frozen:
            wp.launch(multiply, dim=grad.shape[0], device=grad.device, inputs=[grad, frozen[name]], outputs=[grad])
        agreement = (raw, estimator.maps[name].spread) if power > 0 else None
        timed("adam", tex_adam[name].step, grad, config.texture_lr * lr_scale, agreement, power)
    # The maps changed: the next step (and the next map's baseline) needs a fresh render. The
    # old renders go first, so the engine can reuse their memory (one frame batch is 600 MB at
    # 36 x 1024^2).
    image = image_plus = image_minus = None
    image = timed("render", render, params)
    return {"loss": total, "image": image}
