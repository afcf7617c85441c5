"""Figures of an optimization run: convergence curves, uncertainty heatmaps, deformation grids and
image previews, each written as a PNG (atomically, so a crash never leaves a half-written file)."""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # headless: no display on servers or CI, and never a GUI window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

from .errors import WarptexError  # noqa: E402
from .imageio import linear_to_srgb  # noqa: E402

__all__ = [
    "convergence_plot",
    "uncertainty_heatmap",
    "deformation_grid_image",
    "save_preview",
    "difference_image",
    "srgb_encode",
]

BACKGROUND_GRAY = (38, 38, 38)  # masked-out pixels: dark enough to never read as low uncertainty
PHASE_COLORS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")
RUN_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf")


# ---------------------------------------------------------------------------------------------
# writing


def _atomic_target(path) -> tuple[str, str]:
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise WarptexError("output folder does not exist", folder)
    # The temp file must live in the destination folder: os.replace is only atomic within one
    # file system. Created 0666 & ~umask (mkstemp's 0600 would stay on the renamed file).
    for attempt in range(100):
        tmp = os.path.join(folder, f".tmp-{os.getpid()}-{attempt}-{os.path.basename(path)}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return path, tmp
    raise WarptexError("cannot write: no free temporary file name", path)


def _write_png(rgb: np.ndarray, path) -> str:
    """rgb: [H,W,3] uint8."""
    path, tmp = _atomic_target(path)
    try:
        Image.fromarray(np.ascontiguousarray(rgb), mode="RGB").save(tmp, format="PNG")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def _save_figure(fig, path, dpi: int) -> str:
    path, tmp = _atomic_target(path)
    try:
        fig.savefig(tmp, format="png", dpi=dpi)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


# ---------------------------------------------------------------------------------------------
# colour


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Exact piecewise sRGB transfer function (IEC 61966-2-1). Any shape; input clipped to [0, 1]."""
    x = np.clip(np.nan_to_num(np.asarray(linear, dtype=np.float32), nan=0.0), 0.0, 1.0)
    return linear_to_srgb(x)


def _to_uint8(display: np.ndarray) -> np.ndarray:
    return (np.clip(display, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _checker(height: int, width: int, cell: int = 8) -> np.ndarray:
    """[H,W,3] float32 linear checkerboard, the usual 'transparent' backdrop."""
    yy, xx = np.mgrid[0:height, 0:width]
    light = ((yy // cell + xx // cell) % 2 == 0)[..., None]
    return np.where(light, 0.8, 0.5).astype(np.float32) * np.ones(3, np.float32)


def _as_rgb_linear(image: np.ndarray, name: str, backdrop: str = "checker") -> np.ndarray:
    """Accepts [H,W], [H,W,1], [H,W,3] or [H,W,4]; returns [H,W,3] float32 linear, alpha composited."""
    a = np.asarray(image, dtype=np.float32)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4) or a.shape[0] == 0 or a.shape[1] == 0:
        raise WarptexError(f"{name} must be [H,W], [H,W,1], [H,W,3] or [H,W,4], got {a.shape}")
    a = np.nan_to_num(a, nan=0.0, posinf=1.0, neginf=0.0)
    if a.shape[2] == 1:
        return np.repeat(a, 3, axis=2)
    if a.shape[2] == 3:
        return a
    alpha = np.clip(a[..., 3:4], 0.0, 1.0)
    h, w = a.shape[:2]
    if backdrop == "checker":
        under = _checker(h, w)
    else:
        under = np.full((h, w, 3), 0.18, np.float32)  # middle gray in linear terms
    # warptex images are premultiplied (renders: rgb x coverage; targets: rgb x mask), so the
    # backdrop only fills what alpha leaves uncovered.
    return a[..., :3] + under * (1.0 - alpha)


def save_preview(image: np.ndarray, path, backdrop: str = "checker", srgb: bool = True) -> np.ndarray:
    """Write an 8-bit PNG preview of a linear image.

    image: [H,W,3] or [H,W,4] float32 linear ([H,W] / [H,W,1] are shown as gray). Alpha is
    composited over a checkerboard (backdrop="checker") or middle gray (backdrop="gray").
    srgb: encode with the sRGB transfer function; pass False for data maps (roughness, metallic)
    whose values are not colours.
    Returns the written [H,W,3] uint8 array.
    """
    rgb = _as_rgb_linear(image, "preview image", backdrop)
    out = _to_uint8(srgb_encode(rgb) if srgb else rgb)
    _write_png(out, path)
    return out


# ---------------------------------------------------------------------------------------------
# difference


def difference_image(image: np.ndarray, reference: np.ndarray, path, mask: np.ndarray | None = None,
                     vmax: float = 64.0 / 255.0, cmap: str = "viridis") -> np.ndarray:
    """Write |image - reference| of one view as a heatmap PNG of exactly H x W pixels.

    image, reference: [H,W,3|4] float32 linear; compared as displayed (sRGB-encoded, clipped to
        [0, 1]), as the mean over the RGB channels of the absolute difference.
    mask: [H,W]; pixels where mask == 0 are painted dark gray (outside the comparison).
    vmax: the difference shown brightest (default 64/255: 64 8-bit levels); pass one value for
        every view so that they compare. Returns the [H,W] float32 differences (NaN outside).
    """
    a = srgb_encode(np.asarray(image, np.float32)[..., :3])
    b = srgb_encode(np.asarray(reference, np.float32)[..., :3])
    if a.shape != b.shape or a.ndim != 3:
        raise WarptexError(f"difference of images of shapes {a.shape} and {b.shape}")
    diff = np.abs(a - b).mean(axis=-1)
    visible = np.ones(diff.shape, bool) if mask is None else np.asarray(mask) > 0
    out = _to_uint8(_colormap(diff / max(float(vmax), 1e-12), cmap))
    out[~visible] = BACKGROUND_GRAY
    _write_png(out, path)
    return np.where(visible, diff, np.nan).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# uncertainty


def _colormap(values01: np.ndarray, name: str) -> np.ndarray:
    """values01: [...] in [0,1] -> [..., 3] float32 display RGB."""
    return matplotlib.colormaps[name](np.clip(values01, 0.0, 1.0))[..., :3].astype(np.float32)


def uncertainty_heatmap(
    log_variance: np.ndarray,
    path,
    mask: np.ndarray | None = None,
    value: str = "log_variance",
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = "magma",
) -> np.ndarray:
    """Write the per-pixel uncertainty of one view as a heatmap PNG of exactly H x W pixels.

    log_variance: [H,W] float32, s = log(sigma^2) as optimized.
    mask: [H,W] (bool or coverage); pixels where mask == 0 (and non-finite values) are painted
        dark gray, and the colour range ignores them.
    value: "log_variance" (s itself) or "sigma" (exp(s/2)).
    vmin, vmax: colour range; by default the 1st/99th percentile of the visible pixels, pass fixed
        values to compare views or steps.
    Returns the [H,W,3] uint8 array written.
    """
    s = np.asarray(log_variance, dtype=np.float32)
    if s.ndim == 3 and s.shape[2] == 1:
        s = s[..., 0]
    if s.ndim != 2 or s.size == 0:
        raise WarptexError(f"log_variance must be [H,W], got {s.shape}")
    if value == "sigma":
        with np.errstate(over="ignore"):
            v = np.exp(0.5 * s)
    elif value == "log_variance":
        v = s
    else:
        raise WarptexError(f"value must be 'log_variance' or 'sigma', got {value!r}")
    visible = np.isfinite(v)
    if mask is not None:
        m = np.asarray(mask)
        if m.ndim == 3 and m.shape[2] == 1:
            m = m[..., 0]
        if m.shape != s.shape:
            raise WarptexError(f"mask must be [H,W] = {s.shape}, got {m.shape}")
        visible &= m != 0
    lo, hi = vmin, vmax
    if lo is None or hi is None:
        # Percentiles, not min/max: a few saturated pixels would otherwise flatten the whole map.
        vals = v[visible]
        p_lo, p_hi = np.percentile(vals, [1.0, 99.0]) if vals.size else (0.0, 1.0)
        lo = float(p_lo) if lo is None else lo
        hi = float(p_hi) if hi is None else hi
    span = hi - lo if hi > lo else 1.0
    rgb = _colormap((np.where(visible, v, lo) - lo) / span, cmap)
    out = _to_uint8(rgb)
    out[~visible] = BACKGROUND_GRAY
    _write_png(out, path)
    return out


# ---------------------------------------------------------------------------------------------
# deformation grid


def _node_coordinates(nodes: int, size: int) -> np.ndarray:
    """Pixel-centre index [nodes] of each node along an axis ('align corners', as
    kernels/deformation.py: the end nodes sit on the end pixel centres)."""
    if nodes <= 1:
        return np.zeros(max(nodes, 0), np.float32)
    return np.arange(nodes, dtype=np.float32) * ((size - 1) / (nodes - 1))


def grid_node_positions(grid_height: int, grid_width: int, height: int, width: int) -> np.ndarray:
    """Image-plane positions [g_h, g_w, 2] (x, y) of the grid nodes, in pixels from the top-left
    image corner (pixel centres at x + 0.5).

    Placement 'align corners' as in kernels/deformation.py: node (i, j) sits on the centre of pixel
    (j * (W-1)/(g_w-1), i * (H-1)/(g_h-1)), so the corner nodes sit on the corner pixel centres.
    """
    gx, gy = np.meshgrid(_node_coordinates(grid_width, width) + 0.5,
                         _node_coordinates(grid_height, height) + 0.5)
    return np.stack([gx, gy], axis=-1)


def _upsample_bilinear(field: np.ndarray, height: int, width: int) -> np.ndarray:
    """[g_h, g_w, C] node values -> [H, W, C] at pixel centres, bilinear with the node placement of
    grid_node_positions (the offset field the warp applies)."""
    gh, gw = field.shape[:2]

    def axis(size, nodes):
        c = np.arange(size, dtype=np.float64) * ((nodes - 1) / (size - 1)) if size > 1 else np.zeros(1)
        n0 = np.clip(np.floor(c).astype(np.int64), 0, nodes - 1)
        n1 = np.minimum(n0 + 1, nodes - 1)
        return n0, n1, c - n0

    i0, i1, ty = axis(height, gh)
    j0, j1, tx = axis(width, gw)
    tx = tx[None, :, None]
    ty = ty[:, None, None]
    top = field[i0][:, j0] * (1 - tx) + field[i0][:, j1] * tx
    bottom = field[i1][:, j0] * (1 - tx) + field[i1][:, j1] * tx
    return (top * (1 - ty) + bottom * ty).astype(np.float32)


def deformation_grid_image(
    grid: np.ndarray,
    height: int,
    width: int,
    path,
    background: np.ndarray | None = None,
    scale: float = 1.0,
    show_magnitude: bool = False,
    line_spacing: float = 12.0,
    supersample: int = 4,
) -> np.ndarray:
    """Draw a view's deformation grid over an image; writes a PNG of exactly H x W pixels.

    grid: [g_h, g_w, 2] float32 offsets in target pixels, (dx, dy) with y down, node (i, j) = row i,
        column j, placed as in grid_node_positions. The warped target samples the target at
        p + offset, so a drawn node shows where its render pixel reads the target.
    background: [H,W,3|4] float32 linear (sRGB-encoded for display) or None for dark gray.
    scale: multiplies the offsets before drawing, to make sub-pixel deformations visible.
    show_magnitude: blend a heatmap of |offset| (in pixels, unscaled) under the lines.
    line_spacing: at least this many pixels between drawn lines; each drawn line still passes
        through every node along it, so no deformation detail is skipped.
    Returns the [H,W,3] uint8 array written.
    """
    g = np.asarray(grid, dtype=np.float32)
    if g.ndim != 3 or g.shape[2] != 2 or g.shape[0] < 1 or g.shape[1] < 1:
        raise WarptexError(f"deformation grid must be [g,g,2], got {g.shape}")
    height, width = int(height), int(width)
    if height < 1 or width < 1:
        raise WarptexError(f"image size must be positive, got {height}x{width}")
    g = np.nan_to_num(g, nan=0.0, posinf=0.0, neginf=0.0)

    if background is None:
        base = np.full((height, width, 3), np.array(BACKGROUND_GRAY) / 255.0, np.float32)
    else:
        bg = _as_rgb_linear(background, "background", backdrop="gray")
        if bg.shape[:2] != (height, width):
            raise WarptexError(f"background must be [{height},{width},3], got {bg.shape}")
        # Dimmed so the lines stay readable over bright renders.
        base = srgb_encode(bg) * 0.7

    if show_magnitude:
        magnitude = np.linalg.norm(_upsample_bilinear(g, height, width), axis=-1)
        top = float(magnitude.max())
        heat = _colormap(magnitude / top if top > 0 else magnitude, "viridis")
        base = 0.45 * base + 0.55 * heat

    s = max(1, int(supersample))  # PIL lines are aliased: draw large, then filter down
    canvas = Image.fromarray(_to_uint8(base), mode="RGB").resize((width * s, height * s), Image.NEAREST)
    draw = ImageDraw.Draw(canvas)
    gh, gw = g.shape[:2]
    rest = grid_node_positions(gh, gw, height, width)
    moved = rest + g * float(scale)
    step_y = max(1, int(np.ceil(line_spacing / max(height / gh, 1e-6))))
    step_x = max(1, int(np.ceil(line_spacing / max(width / gw, 1e-6))))
    rows = range(0, gh, step_y)
    cols = range(0, gw, step_x)

    def polyline(points: np.ndarray, color, lw: int):
        pts = [(float(x) * s, float(y) * s) for x, y in points]
        if len(pts) == 1:
            x, y = pts[0]
            r = lw
            draw.ellipse([x - r, y - r, x + r, y + r], fill=color)
        else:
            draw.line(pts, fill=color, width=lw, joint="curve")

    # The rest grid, faint, shows where each node would be without deformation.
    for i in rows:
        polyline(rest[i, :], (110, 110, 110), s)
    for j in cols:
        polyline(rest[:, j], (110, 110, 110), s)
    for i in rows:
        polyline(moved[i, :], (255, 214, 10), s)
    for j in cols:
        polyline(moved[:, j], (0, 220, 255), s)

    out = np.asarray(canvas.resize((width, height), Image.LANCZOS).convert("RGB"), dtype=np.uint8)
    _write_png(out, path)
    return out


# ---------------------------------------------------------------------------------------------
# convergence


def _is_single_history(history: Mapping) -> bool:
    return "step" in history and not isinstance(history["step"], Mapping)


def _series(history: Mapping, key: str, n: int, run: str) -> np.ndarray | None:
    if key not in history or history[key] is None:
        return None
    values = list(history[key])
    if len(values) != n:
        raise WarptexError(f"run {run!r}: '{key}' has {len(values)} entries, 'step' has {n}")
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def _phase_spans(steps: np.ndarray, phases: Sequence) -> list[tuple[str, float, float]]:
    """Contiguous runs of one phase label -> (label, first step, step where the next phase begins)."""
    spans: list[list] = []
    for k, label in enumerate(phases):
        label = "" if label is None else str(label)
        if spans and spans[-1][0] == label:
            continue
        if spans:
            spans[-1][2] = steps[k]
        spans.append([label, steps[k], steps[k]])
    if spans:
        # The last phase extends one step beyond its last logged step so it has a visible width.
        last = steps[-1] + (steps[-1] - steps[-2] if len(steps) > 1 else 1)
        spans[-1][2] = last
    return [(a, float(b), float(c)) for a, b, c in spans]


def convergence_plot(history: Mapping, path, title: str = "", phases_from: str | None = None) -> str:
    """Plot loss (log scale, left axis) and PSNR (right axis) against the step; returns the path.

    history: one run, a dict of equal-length per-step lists:
        "step" [N] ints, "loss" [N] floats, "phase" [N] str (optional), "psnr" [N] floats or None
        (optional; None where not evaluated). Other keys are ignored.
      or several runs to overlay, {run name: history}, e.g. {"single-phase": h1, "multi-phase": h2}.
    phases_from: which run's phases shade the background when overlaying runs; by default the
        first run that has more than one phase (else the first run with phases).
    """
    if not isinstance(history, Mapping) or not history:
        raise WarptexError("convergence history must be a non-empty dict")
    runs = {"": history} if _is_single_history(history) else dict(history)
    for name, run in runs.items():
        if not isinstance(run, Mapping) or "step" not in run or "loss" not in run:
            raise WarptexError(f"run {name!r} needs per-step lists 'step' and 'loss'")

    fig, ax_loss = plt.subplots(figsize=(8.0, 4.5))
    ax_psnr = None
    parsed = {}
    for name, run in runs.items():
        steps = np.asarray(list(run["step"]), dtype=np.float64)
        n = len(steps)
        loss = _series(run, "loss", n, name)
        psnr = _series(run, "psnr", n, name)
        phase = list(run["phase"]) if run.get("phase") is not None else None
        if phase is not None and len(phase) != n:
            raise WarptexError(f"run {name!r}: 'phase' has {len(phase)} entries, 'step' has {n}")
        parsed[name] = (steps, loss, psnr, phase)

    shade_name = phases_from
    if shade_name is None:
        with_phases = [k for k, v in parsed.items() if v[3] is not None and len(v[0])]
        multi = [k for k in with_phases if len({str(p) for p in parsed[k][3]}) > 1]
        shade_name = (multi or with_phases or [None])[0]
    elif shade_name not in parsed:
        raise WarptexError(f"phases_from {shade_name!r} is not one of the runs {list(parsed)}")

    if shade_name is not None and parsed[shade_name][3] is not None and len(parsed[shade_name][0]):
        steps, _, _, phase = parsed[shade_name]
        colors: dict[str, str] = {}
        for label, start, end in _phase_spans(steps, phase):
            color = colors.setdefault(label, PHASE_COLORS[len(colors) % len(PHASE_COLORS)])
            ax_loss.axvspan(start, end, color=color, alpha=0.12, lw=0)
            ax_loss.axvline(start, color=color, alpha=0.5, lw=0.8)
            # Labels sit just above the axes in axes-fraction y, independent of the log scale.
            ax_loss.text(
                (start + end) / 2, 1.01, label, transform=ax_loss.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=8, color=color, clip_on=False,
            )

    single = len(parsed) == 1
    any_psnr = any(p is not None and np.isfinite(p).any() for _, _, p, _ in parsed.values())
    if any_psnr:
        ax_psnr = ax_loss.twinx()
    any_loss = False
    for k, (name, (steps, loss, psnr, _)) in enumerate(parsed.items()):
        color = RUN_COLORS[k % len(RUN_COLORS)]
        # Log axes cannot show zero or negative losses; they become gaps rather than errors.
        positive = np.where(loss > 0, loss, np.nan)
        if np.isfinite(positive).any():
            any_loss = True
        label = "loss" if single else f"{name} loss"
        ax_loss.plot(steps, positive, color="#1f77b4" if single else color, lw=1.4, label=label)
        if ax_psnr is not None and psnr is not None:
            ok = np.isfinite(psnr)
            label = "PSNR" if single else f"{name} PSNR"
            ax_psnr.plot(
                steps[ok], psnr[ok], color="#d62728" if single else color, lw=1.2,
                ls="--", marker="o" if ok.sum() < 30 else None, ms=3, label=label,
            )
    if any_loss:
        ax_loss.set_yscale("log")
    ax_loss.set_xlabel("step")
    ax_loss.set_ylabel("loss")
    ax_loss.grid(True, which="major", alpha=0.3)
    handles, labels = ax_loss.get_legend_handles_labels()
    if ax_psnr is not None:
        ax_psnr.set_ylabel("PSNR (dB)")
        h2, l2 = ax_psnr.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    ax_loss.legend(handles, labels, loc="best", fontsize=8, framealpha=0.85)
    if title:
        # Padded so the title clears the phase labels.
        ax_loss.set_title(title, pad=16)
    fig.tight_layout()
    return _save_figure(fig, path, dpi=110)
