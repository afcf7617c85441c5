"""The quality benchmark (`warptex bench --suite clean|rates|misalign|hallucinate|colour|lighting|
starts`): the optimizer judged as a user would, with its defaults, from the starts a user has,
on clean targets and on each way generative targets fail. Every row names its asset; the ground
truth is the asset's own texture (synthetic protocol, warptex/synthetic.py).

Sizes (texture side, views, image side): quick 256 / 12 / 128 (CPU), medium 1024 / 24 / 512,
paper 2048 / 36 / 1024 (GPU). Shader `lambert`, HDR, the base colour optimized, so that the
exact-gradient reference (warptex/reference/exact_gradient.py) applies.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .config import inlier_quantiles, preset
from .corrupt import CorruptionConfig, apply_displacement, corrupt_views
from .failures import frame_cameras, colour_shift, hallucinate, shift_cameras
from .optimize import optimize
from .synthetic import DegradeConfig, SyntheticCase, degrade_textures, evaluate
from .textures import Textures


@dataclass(frozen=True)
class QualitySize:
    texture: int
    views: int
    resolution: int
    heldout: int


QUALITY_SIZES = {
    "quick": QualitySize(256, 12, 128, 4),
    "medium": QualitySize(1024, 24, 512, 8),
    "paper": QualitySize(2048, 36, 1024, 8),
}
ROBUST = ("uncertainty", "deformation", "single_phase", "multiphase")
QUALITY_SUITES = ("clean", "rates", "misalign", "mattes", "hallucinate", "colour", "lighting", "starts")
METRICS = ("train_psnr_masked", "heldout_psnr_masked", "train_ssim_masked", "heldout_ssim_masked", "texture_psnr")


def point_light_rig():
    """The quality suites' light rig, named here so that their figures do not move with the
    engines' default lighting: the three-point rig plus ambient (`--env none`)."""
    from .lights import default_light_rig

    return default_light_rig("none")


def quality_case(asset, size: QualitySize, device, shader="lambert", seed=0, lights=None,
                 overrides: dict | None = None) -> SyntheticCase:
    """Clean renders of `asset` (a path, or None / 'default' for the bundled asset) with every base
    colour map resampled to size.texture; targets = the clean training renders; start = flat 0.5.
    `overrides` (e.g. steps) apply to every run of the case."""
    from .cameras import fibonacci_cameras, random_cameras
    from .engine import Renderer
    from .jobs import load_asset
    from .procedural import default_scene
    from .scene import resize_map

    scene = default_scene(texture_size=size.texture, stand=False) if asset in (None, "default") else load_asset(asset)
    for m in scene.materials:
        if m.base_color is not None and m.base_color.shape[:2] != (size.texture, size.texture):
            m.base_color = resize_map(m.base_color, size.texture, size.texture)
    renderer = Renderer(scene, shader=shader, device=device, lights=lights or point_light_rig())
    center, radius = scene.bounding_sphere()
    train = fibonacci_cameras(center, radius, size.views, size.resolution, size.resolution)
    held = random_cameras(center, radius, size.heldout, size.resolution, size.resolution, seed=seed + 101,
                          elevation_range_deg=(-40, 70))
    true = Textures.from_scene(scene)
    clean_train = renderer.render_numpy(train, true)
    clean_held = renderer.render_numpy(held, true)
    start = degrade_textures(true, DegradeConfig(maps=("base_color",), flat=True))
    return SyntheticCase(renderer, train, held, clean_train, clean_held, clean_train[..., :3].copy(),
                         clean_train[..., 3].copy(), true, start,
                         {"asset": str(asset or "default"), "overrides": dict(overrides or {})})


def _grid_stats(result, displacement, masks) -> dict:
    """RMS of the grid offsets over covered pixels, and with a known displacement the fraction of
    it the grids recovered: 1 - rms(G - u) / rms(u)."""
    from .reference.deformation import upsample_grid_dense

    grids = result.grids
    H, W = masks.shape[1:]
    field = upsample_grid_dense(grids, H, W)
    on = masks > 0.5
    out = {"grid_rms_px": float(np.sqrt((field[on] ** 2).sum(-1).mean()))}
    if displacement is not None:
        u = displacement[on]
        out["displacement_rms_px"] = float(np.sqrt((u ** 2).sum(-1).mean()))
        out["grid_recovery"] = float(1 - np.sqrt(((field[on] - u) ** 2).sum(-1).mean()) / max(out["displacement_rms_px"], 1e-9))
    return out


def fit(case, method: str, targets=None, masks=None, start=None, displacement=None, label=None, tint=False,
        **overrides) -> dict:
    """One optimize run of preset `method` with its defaults (plus `overrides`) on the base colour;
    metrics against the truth, grid statistics, wall time."""
    config = preset(method, maps=("base_color",), log_every=50, **{**case.corruption.get("overrides", {}), **overrides})
    targets = case.targets if targets is None else targets
    masks = case.masks if masks is None else masks
    start = case.start_textures if start is None else start
    t0 = time.perf_counter()
    result = optimize(case.renderer, case.train, targets, masks, config, textures=start)
    wall = time.perf_counter() - t0
    row = {"asset": case.corruption.get("asset"), "method": label or method, **_metrics(case, result.textures),
           "wall_s": wall}
    if config.use_deformation:
        row.update(_grid_stats(result, displacement, case.clean_train[..., 3]))
    if tint:
        row["tint"] = texture_tint(case, result.textures)
    if result.colour_transforms is not None:
        row["colour_map_deviation"] = float(np.abs(result.colour_transforms - np.eye(3, 4)).max())
    clipped = _clipped_views(result)
    if clipped is not None:
        row["colour_clipped_views"] = clipped
    if result.matte_erosions is not None and config.use_deformation:
        row["matte_erosion"] = float(np.median(result.matte_erosions))
    return row


def _clipped_views(result) -> int | None:
    """How many views the colour fits last fitted without their clipped pixels
    (OptimizeResult.colour_clipped_views); None where the result does not say."""
    views = getattr(result, "colour_clipped_views", None)
    return None if views is None else int(np.sum(views))


def _metrics(case, textures) -> dict:
    ev = evaluate(case, textures, with_flip=False)
    return {k: ev.get(k) for k in METRICS}


def texture_tint(case, textures) -> float:
    """Largest per-channel mean error of the base colour inside the UV islands (linear units): a
    tint shows as a mean offset that noise does not have."""
    from .seams import island_mask

    a = textures.image("base_color", 0)
    b = case.true_textures.image("base_color", 0)
    if case.island is None:
        case.island = island_mask(case.renderer.scene, 0, a.shape[0], a.shape[1], margin=0.0)
    return float(np.abs((a - b)[case.island].mean(0)).max())


# -- suites -------------------------------------------------------------------------------------

def suite_clean(case, exact=True, **_):
    """Clean targets from a flat start: what robustness costs where there is nothing to correct,
    and (exact) the finite-difference noise floor against the exact-gradient fit."""
    rows = [{"asset": case.corruption["asset"], "method": "start (flat 0.5)", **_metrics(case, case.start_textures)}]
    for method in ("plain",) + ROBUST + ("paper",):
        rows.append(fit(case, method))
    if exact:
        from .reference.exact_gradient import exact_fit

        cfg = preset("plain", **case.corruption["overrides"])
        t0 = time.perf_counter()
        tex = exact_fit(case.renderer, case.train, case.targets, case.masks, case.start_textures, steps=cfg.steps,
                        lr=cfg.texture_lr, lr_decay=cfg.lr_decay, betas=cfg.adam_betas, adam_eps=cfg.adam_eps)
        rows.append({"asset": case.corruption["asset"], "method": "exact gradient (plain loss, same rates)",
                     **_metrics(case, tex), "wall_s": time.perf_counter() - t0})
    return rows


RATE_SWEEP = {"texture_lr": (5e-3, 1e-2, 2e-2, 4e-2), "lr_decay": (1.0, 0.05)}


def _standard_corruption(case, seed=0):
    """The paper's protocol at a size-relative strength: elastic warp peaking at 0.8% of the image
    side (1 px at 128, 4 at 512, 8 at 1024) and 2 opaque boxes per view."""
    side = case.train.width
    c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                      CorruptionConfig(seed=seed, amplitude_px=0.008 * side, box_count_range=(2, 2)))
    return c.corrupted, c.masks, c.displacements


def suite_rates(case, draws: int = 1, **_):
    """The default rates against a sweep of rate x schedule: multiphase on the standard
    corruption, and plain on clean targets. With `draws` > 1 the corruption is drawn that many
    times (seeds 0 .. draws-1) and each multiphase row is the mean over the draws, with each
    draw's train PSNR in `draw_train_psnr`: which rate wins one draw is mostly the draw's luck
    (Suzanne, quick size, the defaults: 44.16 / 40.16 / 32.57 dB for seeds 0 / 1 / 2; session 15)."""
    corrupted = [_standard_corruption(case, seed) for seed in range(draws)]
    settings = [("(defaults)", {})] + [(f"lr {lr:g} decay {decay:g}", {"texture_lr": lr, "lr_decay": decay})
                                       for lr in RATE_SWEEP["texture_lr"] for decay in RATE_SWEEP["lr_decay"]]
    rows = []
    for label, rates in settings:
        runs = [fit(case, "multiphase", tgt, msk, displacement=d, label=f"multiphase {label}", **rates)
                for tgt, msk, d in corrupted]
        rows.append(_mean_of_draws(runs))
    for label, rates in settings:
        rows.append(fit(case, "plain", label=f"plain {label}", **rates))
    return rows


def _mean_of_draws(runs: list[dict]) -> dict:
    """One row from the same fit on several corruption draws: numeric metrics averaged."""
    if len(runs) == 1:
        return runs[0]
    row = dict(runs[0])
    for key, value in runs[0].items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            values = [r.get(key) for r in runs]
            row[key] = None if any(v is None for v in values) else float(np.mean(values))
    row["draws"] = len(runs)
    row["draw_train_psnr"] = [r["train_psnr_masked"] for r in runs]
    return row


def rendered_shift(case, px: float):
    """The clean training views rendered `px` pixels off in a random direction per view (the
    cameras' principal points moved, failures.shift_cameras): a sharp, misaligned target, as a
    generative model's is, rather than a bilinear resample of the clean one. Until session 9 the
    rigid rows resampled the clean render (failures.shift_views), which also blurred it.
    Returns (targets, masks, displacements)."""
    cameras, disp = shift_cameras(case.train, px)
    images = case.renderer.render_numpy(cameras, case.true_textures)
    return images[..., :3].copy(), images[..., 3].copy(), disp


def rendered_framing(case, kind: str, px: float):
    """The clean training views rendered zoomed or turned about their principal points
    (failures.frame_cameras), sharp, the object's farthest pixel `px` pixels off. Returns
    (targets, masks, displacements)."""
    cameras, disp = frame_cameras(case.train, case.clean_train[..., 3], kind, px)
    images = case.renderer.render_numpy(cameras, case.true_textures)
    return images[..., :3].copy(), images[..., 3].copy(), disp


MISALIGNMENTS = ("elastic", "rigid", "zoom", "roll")

MATTE_BACKGROUND = (1.0, 1.0, 1.0)
"""The generated images' background the mattes are cut from (white, as image-to-3D models give)."""


def matte_targets(case, kind: str, px: int):
    """The clean training views as background removal hands them over: drawn over
    MATTE_BACKGROUND, with a matte eroded or dilated (kind "erode" / "dilate") by `px` pixels
    (binary erosion / dilation of the silhouette, `px` iterations), the colours premultiplied by
    it as `warptex optimize` does with a PNG's alpha: an eroded matte cuts the object's edge, a
    dilated one keeps a ring of background. Returns (targets, masks)."""
    from scipy.ndimage import binary_dilation, binary_erosion

    op = {"erode": binary_erosion, "dilate": binary_dilation}[kind]
    coverage = case.clean_train[..., 3:4]
    over = case.clean_train[..., :3] + (1.0 - coverage) * np.asarray(MATTE_BACKGROUND, np.float32)
    masks = np.stack([op(m > 0.5, iterations=px) for m in coverage[..., 0]]).astype(np.float32)
    return (over * masks[..., None]).astype(np.float32), masks


def suite_mattes(case, pixels=(1, 2), **_):
    """Clean colours with mattes eroded or dilated by 1-2 px (matte_targets): plain (no grids)
    and multiphase, and the shared erosion multiphase found (matte_erosion, px)."""
    rows = [fit(case, "multiphase", label="multiphase, clean targets")]
    for kind in ("erode", "dilate"):
        for px in pixels:
            tgt, msk = matte_targets(case, kind, px)
            for method in ("plain", "multiphase"):
                row = fit(case, method, tgt, msk, label=f"{method}, {kind} {px} px")
                row.update(kind=kind, matte_px=px)
                rows.append(row)
    return rows


def suite_misalign(case, shifts=(2, 4, 8), kinds=MISALIGNMENTS, **_):
    """Misalignment only: elastic warps, and views drawn off their cameras (rendered sharp:
    shifted, zoomed or turned), 2, 4 and 8 px; uncertainty-only against multiphase, the share of
    the displacement the grids and cameras recovered, and the clean run."""
    rows = [fit(case, "multiphase", label="multiphase, clean targets")]
    for kind in kinds:
        for px in shifts:
            if kind == "elastic":
                c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                                  CorruptionConfig(seed=0, amplitude_px=px, amplitude_jitter=0.0, box_count_range=(0, 0)))
                tgt, msk, disp = c.corrupted, c.masks, c.displacements
            elif kind == "rigid":
                tgt, msk, disp = rendered_shift(case, px)
            else:
                tgt, msk, disp = rendered_framing(case, kind, px)
            for method in ("uncertainty", "multiphase"):
                row = fit(case, method, tgt, msk, displacement=disp, label=f"{method}, {kind} {px} px")
                row.update(kind=kind, shift_px=px)
                rows.append(row)
    return rows


LOW_QUANTILE = inlier_quantiles(0.25)
"""`warptex optimize --inlier-quantile 0.25`: the robust fits' inlier level from the lower quartile."""


def suite_hallucinate(case, fractions=(0.1, 0.3, 0.5), **_):
    """Hallucinated regions covering 10/30/50% of the object's pixels in every view, as opaque
    boxes or as pasted texture; plain, uncertainty-only and multiphase, with the median and with
    the lower quartile as the inliers' level."""
    rows = [fit(case, "multiphase", label="multiphase, clean targets")]
    for mode in ("box", "paste"):
        for f in fractions:
            tgt = case.clean_train[..., :3].copy()
            for v in range(len(tgt)):
                tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], f, mode, np.random.default_rng([0, v, 3]))
            for method, label, extra in (("plain", "plain", {}), ("uncertainty", "uncertainty", {}),
                                         ("multiphase", "multiphase", {}),
                                         ("multiphase", "multiphase, inlier quantile 0.25", LOW_QUANTILE)):
                row = fit(case, method, tgt, label=f"{label}, {mode} {int(f * 100)}%", **extra)
                row.update(mode=mode, fraction=f)
                rows.append(row)
    return rows


CAST_KINDS = ("hue", "exposure", "white_balance", "mixed")


def _cast_views(images: np.ndarray, kind: str) -> np.ndarray:
    """A copy of views [V,H,W,3] with every third view (1, 4, 7, ...) cast by `kind` ("mixed":
    hue, exposure and white balance in turn), each view's cast seeded by its index."""
    out = images.copy()
    for i, v in enumerate(range(1, len(images), 3)):
        k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
        out[v], _ = colour_shift(out[v], k, np.random.default_rng([0, v, 5]))
    return out


def suite_colour(case, draws: int = 1, **_):
    """A third of the views with a whole-view colour cast (hue, exposure, white balance, or one of
    each): multiphase with and without the per-view colour maps, the paper's settings, and the
    unshifted run; then the same casts on top of the standard corruption, against it unshifted.
    `tint` is the largest mean per-channel error of the texture. With `draws` > 1 the standard
    corruption is drawn that many times (seeds 0 .. draws-1) and each of its rows, unshifted and
    cast alike, is the mean over the draws (`_mean_of_draws`): the cost of a cast is then read
    against the same draws' unshifted mean, not one draw's luck."""
    base = fit(case, "multiphase", label="multiphase, unshifted")
    base["tint"] = None
    rows = [base]
    for kind in CAST_KINDS:
        tgt = _cast_views(case.clean_train[..., :3], kind)
        for label, method, extra in (("multiphase", "multiphase", {}),
                                     ("multiphase, no colour maps", "multiphase", {"colour_correction": False}),
                                     ("paper settings", "paper", {})):
            config = preset(method, maps=("base_color",), **{**case.corruption["overrides"], **extra})
            result = optimize(case.renderer, case.train, tgt, case.masks, config, textures=case.start_textures)
            row = {"asset": case.corruption["asset"], "method": f"{label}, {kind}", **_metrics(case, result.textures),
                   "tint": texture_tint(case, result.textures), "kind": kind,
                   "colour_clipped_views": _clipped_views(result)}
            rows.append(row)
    # The same casts on realistic targets (the standard corruption: elastic warp and boxes), where
    # the unshifted run is not at the clean targets' 80-100 dB and a 0.5 dB budget can be read.
    corrupted = [_standard_corruption(case, seed) for seed in range(draws)]
    rows.append({**_mean_of_draws([fit(case, "multiphase", std, std_masks, displacement=disp, tint=True,
                                       label="multiphase, standard corruption") for std, std_masks, disp in corrupted]),
                 "kind": "none, standard corruption"})
    for kind in CAST_KINDS:
        runs = [fit(case, "multiphase", _cast_views(std, kind), std_masks, displacement=disp, tint=True,
                    label=f"multiphase, standard corruption + {kind}") for std, std_masks, disp in corrupted]
        rows.append({**_mean_of_draws(runs), "kind": f"{kind}, standard corruption"})
    return rows


def suite_lighting(case, device=None, **_):
    """Targets rendered under another light rig (baked, inconsistent lighting): the default RGB
    loss against the paper's YCoCg weighting, and plain."""
    from .engine import Renderer
    from .lights import LightRig

    other = LightRig(directions=np.array([[-0.6, 0.5, 0.6], [0.8, 0.3, -0.2]], np.float32),
                     colors=np.array([[1.2, 1.0, 0.8], [0.25, 0.3, 0.45]], np.float32),
                     ambient=np.array([0.12, 0.12, 0.14], np.float32))
    lit = Renderer(case.renderer.scene, shader="lambert", device=case.renderer.device, lights=other)
    tgt = lit.render_numpy(case.train, case.true_textures)[..., :3]
    rows = []
    for label, method, extra in (("plain", "plain", {}), ("multiphase (RGB)", "multiphase", {}),
                                 ("multiphase, YCoCg (0.1, 1, 1)", "multiphase",
                                  {"ycocg": True, "color_weights": (0.1, 1.0, 1.0)}),
                                 ("multiphase, no colour maps", "multiphase", {"colour_correction": False}),
                                 ("paper settings", "paper", {})):
        rows.append(fit(case, method, tgt, label=f"{label}, other light rig", **extra))
    return rows


def suite_starts(case, shifts=(2, 4), **_):
    """Each start a user may have (the asset's true texture, flat 0.5, shading-aware
    back-projection) with the standard corruption: the start and the multiphase result; then
    the true texture under rigid shifts alone."""
    from .initialization import initial_textures

    targets, masks, disp = _standard_corruption(case)
    rows = []
    for name in ("asset", "flat", "backproject"):
        start = initial_textures(case.renderer, case.train, targets, masks, method=name, start=case.true_textures)
        before = {"asset": case.corruption["asset"], "method": f"start: {name}", **_metrics(case, start)}
        after = fit(case, "multiphase", targets, masks, start=start, displacement=disp, label=f"multiphase from {name}")
        after["start_train_psnr"] = before["train_psnr_masked"]
        after["start_train_ssim"] = before["train_ssim_masked"]
        rows += [before, after]
    # Issue 10's point 6 without the elastic warp's resampling blur: rigid shifts alone, rendered,
    # from the true texture (what the optimizer does to a right start under misaligned targets).
    for px in shifts:
        tgt, msk, d = rendered_shift(case, px)
        rows.append(fit(case, "multiphase", tgt, msk, start=case.true_textures, displacement=d,
                        label=f"multiphase from asset, rigid {px} px only"))
    return rows


SUITE_FUNCTIONS = {"clean": suite_clean, "rates": suite_rates, "misalign": suite_misalign, "mattes": suite_mattes,
                   "hallucinate": suite_hallucinate, "colour": suite_colour, "lighting": suite_lighting,
                   "starts": suite_starts}


def run_quality_suite(name, size_name, device, asset=None, overrides=None, **kwargs):
    size = QUALITY_SIZES[size_name] if isinstance(size_name, str) else size_name
    case = quality_case(asset, size, device, overrides=overrides)
    return SUITE_FUNCTIONS[name](case, device=device, **kwargs)


def quality_main(args, device, device_name) -> None:
    """`warptex bench --suite clean|...|quality`: every asset, every suite; JSON after each."""
    from .jobs import write_json
    from .bench import _jsonable

    suites = [x for name in args.suite.split(",") for x in (QUALITY_SUITES if name == "quality" else (name,))]
    size = QUALITY_SIZES[args.size]
    if getattr(args, "views", None):
        size = replace(size, views=args.views)
    out = {"device": device_name, "size": args.size, "workload": size.__dict__, "suites": {}}
    if getattr(args, "colour_init", None):
        out["colour_init"] = args.colour_init
    for asset in getattr(args, "assets", None) or [None]:
        for suite in suites:
            t0 = time.perf_counter()
            kwargs = ({"exact": args.size == "quick"} if suite == "clean" else
                      {"draws": getattr(args, "draws", 1) or 1} if suite in ("rates", "colour") else {})
            overrides = {k: v for k, v in (("steps", getattr(args, "steps", None)),
                                           ("colour_init", getattr(args, "colour_init", None))) if v}
            rows = run_quality_suite(suite, size, device, asset, overrides=overrides or None, **kwargs)
            out["suites"][f"{suite}:{asset or 'default'}"] = {"rows": rows, "seconds": time.perf_counter() - t0}
            views = f" ({size.views} views)" if size.views != QUALITY_SIZES[args.size].views else ""
            print(f"\n## {suite} — {asset or 'bundled procedural asset'} — {args.size}{views} — {device_name} "
                  f"({time.perf_counter() - t0:.0f} s)\n", flush=True)
            print(quality_table(rows), flush=True)
            write_json(args.out, _jsonable(out))
    print(f"\nwrote {args.out}")


def quality_table(rows) -> str:
    cols = ["asset", "method", "train_psnr_masked", "heldout_psnr_masked", "train_ssim_masked", "texture_psnr",
            "grid_rms_px", "grid_recovery", "tint", "wall_s"]
    present = [c for c in cols if any(r.get(c) is not None for r in rows)]
    head = {"train_psnr_masked": "train PSNR", "heldout_psnr_masked": "held-out PSNR", "train_ssim_masked": "train SSIM",
            "texture_psnr": "texture PSNR", "grid_rms_px": "grid RMS px", "grid_recovery": "grid recovery",
            "tint": "tint", "wall_s": "s"}
    lines = ["| " + " | ".join(head.get(c, c) for c in present) + " |", "|" + "---|" * len(present)]
    for r in rows:
        cells = []
        for c in present:
            v = r.get(c)
            cells.append("–" if v is None else (f"{v:.3f}" if isinstance(v, float) and abs(v) < 10 else
                                                f"{v:.2f}" if isinstance(v, float) else str(v)))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


__all__ = ["QUALITY_SIZES", "QUALITY_SUITES", "quality_case", "fit", "run_quality_suite", "quality_table",
           "texture_tint"] + [f"suite_{n}" for n in QUALITY_SUITES]
