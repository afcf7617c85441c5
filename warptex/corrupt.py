"""Synthetic corruption of target views (paper Sec. 4.3): a random smooth elastic deformation
stands in for the geometric misalignment of AI-generated targets, random opaque colored boxes for
their semantic hallucinations. Everything is seeded and recorded so that benchmarks can compare
against the known truth.

Displacement convention (used by every function here):
    displacement[y, x] = (u_x, u_y) in pixels, u_x along columns (right), u_y along rows (down);
    corrupted(p) = image(p - u(p))  -- content moves by +u.
A deformation grid G that re-aligns the corrupted target through W(I, G)(p) = I(p + G(p))
therefore recovers G(p) ~ +u(p) (exactly +u for a constant field).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy import ndimage

from .errors import WarptexError

# Noise lattice spacing in units of the correlation length; a few lattice cells per correlation
# length keep the cubic-spline upsampling smooth while the lattice stays tiny at any resolution.
_CELLS_PER_SIGMA = 4.0
_TRUNCATE = 3.0  # gaussian filter support (sigmas), also the lattice margin so edges are unbiased


@dataclass
class CorruptionConfig:
    """Parameters of the synthetic corruption; lengths scale with the image size."""

    elastic_amplitude: float = 0.004
    """Peak displacement magnitude, as a fraction of the image's larger side (4.1 px at 1024^2)."""
    amplitude_px: float | None = None
    """Peak displacement in pixels; overrides `elastic_amplitude` when set."""
    amplitude_jitter: float = 0.5
    """Each view's peak is drawn uniformly from [(1 - jitter) * peak, peak]; 0 = always the peak."""
    elastic_scale: float = 0.15
    """Correlation length (gaussian sigma of the smoothed noise), fraction of the larger side."""
    box_count_range: tuple[int, int] = (2, 5)
    """Inclusive range of the number of occlusion boxes per view; (0, 0) disables boxes."""
    box_size_range: tuple[float, float] = (0.05, 0.15)
    """Range of each box side (width, height drawn independently), fraction of smaller side."""
    boxes_on_object_only: bool = True
    """Place box centres on covered pixels (mask > 0.5) when masks are given."""
    seed: int = 0
    """Base seed; view v draws from generators seeded by (seed, v, stream)."""

    def peak_px(self, height: int, width: int) -> float:
        """Configured peak displacement in pixels for an image of this size."""
        if self.amplitude_px is not None:
            return float(self.amplitude_px)
        return float(self.elastic_amplitude) * max(height, width)


@dataclass
class CorruptionResult:
    """Output of `corrupt_views`."""

    corrupted: np.ndarray  # [V,H,W,C] float32 linear, warped then boxed
    masks: np.ndarray | None  # [V,H,W] float32 in [0,1], input masks warped (boxes keep the mask)
    displacements: np.ndarray  # [V,H,W,2] float32 px (u_x, u_y): corrupted(p) = image(p - u(p))
    box_masks: np.ndarray  # [V,H,W] bool, True where a box was painted
    record: dict = field(default_factory=dict)  # JSON-serialisable: config and per-view draws


def elastic_displacement(height: int, width: int, amplitude_px: float, scale: float,
                         rng: np.random.Generator) -> np.ndarray:
    """Smooth random displacement field.

    Gaussian-filtered white noise (sigma = `scale` * max(height, width) pixels), built on a coarse
    lattice and cubic-spline upsampled, so the field's shape does not depend on the resolution.
    Returns [height, width, 2] float32 pixels (u_x, u_y), scaled so that the maximum of |u| over
    the image equals `amplitude_px` exactly (all zeros when `amplitude_px` is 0).
    """
    if height < 1 or width < 1:
        raise WarptexError(f"elastic_displacement: image size must be positive, "
                           f"got {height}x{width}")
    if scale <= 0:
        raise WarptexError(f"elastic_displacement: scale must be > 0, got {scale}")
    if amplitude_px < 0:
        raise WarptexError(f"elastic_displacement: amplitude_px must be >= 0, got {amplitude_px}")
    sigma_px = scale * max(height, width)
    cell_px = sigma_px / _CELLS_PER_SIGMA
    margin = int(np.ceil(_TRUNCATE * _CELLS_PER_SIGMA))
    lattice_h = int(np.ceil(height / cell_px)) + 1 + 2 * margin
    lattice_w = int(np.ceil(width / cell_px)) + 1 + 2 * margin
    noise = rng.standard_normal((2, lattice_h, lattice_w))
    smooth = np.stack([ndimage.gaussian_filter(n, _CELLS_PER_SIGMA, mode="wrap", truncate=_TRUNCATE)
                       for n in noise])
    # Pixel centres (x + 0.5, y + 0.5) in lattice coordinates.
    ly = (np.arange(height) + 0.5) / cell_px + margin
    lx = (np.arange(width) + 0.5) / cell_px + margin
    gy, gx = np.meshgrid(ly, lx, indexing="ij")
    coords = np.stack([gy.ravel(), gx.ravel()])
    u = np.stack([ndimage.map_coordinates(s, coords, order=3, mode="nearest").reshape(height, width)
                  for s in smooth], axis=-1)
    peak = np.sqrt((u * u).sum(-1)).max()
    if amplitude_px == 0 or peak == 0:
        return np.zeros((height, width, 2), np.float32)
    return (u * (amplitude_px / peak)).astype(np.float32)


def apply_displacement(image: np.ndarray, displacement: np.ndarray) -> np.ndarray:
    """Resample `image` so its content moves by +u: out(p) = image(p - u(p)), bilinear.

    image [H,W,C] (or [H,W]) float; displacement [H,W,2] float pixels (u_x, u_y). Samples that fall
    outside the image take the nearest edge pixel. Returns float32 of `image`'s shape. A constant
    integer field (dx, dy) gives out[y, x] = image[y - dy, x - dx] away from the edges.
    """
    image = np.asarray(image)
    displacement = np.asarray(displacement)
    squeeze = image.ndim == 2
    if squeeze:
        image = image[..., None]
    if image.ndim != 3 or displacement.shape != image.shape[:2] + (2,):
        raise WarptexError(f"apply_displacement: expected image [H,W,C] and displacement [H,W,2], "
                           f"got {image.shape} and {displacement.shape}")
    h, w = image.shape[:2]
    gy, gx = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64),
                         indexing="ij")
    coords = np.stack([(gy - displacement[..., 1]).ravel(), (gx - displacement[..., 0]).ravel()])
    out = np.stack([ndimage.map_coordinates(image[..., c].astype(np.float64), coords, order=1,
                                            mode="nearest").reshape(h, w)
                    for c in range(image.shape[2])], axis=-1).astype(np.float32)
    return out[..., 0] if squeeze else out


def random_boxes(height: int, width: int, count_range: tuple[int, int],
                 size_range: tuple[float, float], rng: np.random.Generator,
                 mask: np.ndarray | None = None) -> list[dict]:
    """Random axis-aligned boxes, each a dict with integer pixel bounds and a linear RGB colour:
    {"x0", "y0", "x1", "y1", "color": [r, g, b]}, covering columns x0 <= x < x1, rows y0 <= y < y1,
    clipped to the image and at least one pixel in each direction.

    The count is uniform in the inclusive `count_range`; each side is uniform in `size_range` times
    min(height, width); colours are uniform in [0,1]^3. With `mask` [H,W] (> 0.5 = covered) the box
    centres are drawn among covered pixels (uniform over the image if none is covered).
    """
    lo, hi = int(count_range[0]), int(count_range[1])
    if lo < 0 or hi < lo:
        raise WarptexError(f"random_boxes: bad count_range {count_range}")
    smin, smax = float(size_range[0]), float(size_range[1])
    if smin <= 0 or smax < smin:
        raise WarptexError(f"random_boxes: bad size_range {size_range}")
    count = int(rng.integers(lo, hi + 1))
    covered = None
    if mask is not None:
        covered = np.flatnonzero(np.asarray(mask).reshape(height, width) > 0.5)
        if covered.size == 0:
            covered = None
    side = min(height, width)
    boxes = []
    for _ in range(count):
        bw = max(1, int(round(rng.uniform(smin, smax) * side)))
        bh = max(1, int(round(rng.uniform(smin, smax) * side)))
        if covered is not None:
            idx = int(covered[rng.integers(covered.size)])
            cy, cx = idx // width + 0.5, idx % width + 0.5
        else:
            cy, cx = rng.uniform(0, height), rng.uniform(0, width)
        x0 = min(max(int(round(cx - bw / 2)), 0), width - 1)
        y0 = min(max(int(round(cy - bh / 2)), 0), height - 1)
        x1 = min(max(x0 + 1, int(round(cx + bw / 2))), width)
        y1 = min(max(y0 + 1, int(round(cy + bh / 2))), height)
        color = [float(c) for c in rng.uniform(0.0, 1.0, 3)]
        boxes.append({"x0": x0, "y0": y0, "x1": x1, "y1": y1, "color": color})
    return boxes


def draw_boxes(image: np.ndarray, boxes: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Paint opaque boxes over a copy of `image` [H,W,C] float32.

    The first min(C, 3) channels take the box colour; further channels (alpha/coverage) are left
    alone, since a hallucination lies on the object. Returns (painted [H,W,C] float32,
    box_mask [H,W] bool).
    """
    out = np.array(image, dtype=np.float32, copy=True)
    if out.ndim != 3:
        raise WarptexError(f"draw_boxes: expected image [H,W,C], got {out.shape}")
    box_mask = np.zeros(out.shape[:2], bool)
    n = min(out.shape[2], 3)
    for b in boxes:
        out[b["y0"]:b["y1"], b["x0"]:b["x1"], :n] = np.asarray(b["color"][:n], np.float32)
        box_mask[b["y0"]:b["y1"], b["x0"]:b["x1"]] = True
    return out, box_mask


def _view_rng(seed: int, view: int, stream: int) -> np.random.Generator:
    # One stream per (view, corruption kind): adding views or toggling boxes leaves the other
    # draws unchanged.
    return np.random.default_rng([int(seed), int(view), int(stream)])


def corrupt_views(images: np.ndarray, masks: np.ndarray | None = None,
                  config: CorruptionConfig | None = None) -> CorruptionResult:
    """Corrupt each view: warp by a fresh elastic displacement, then paint occlusion boxes.

    images [V,H,W,C] float32 linear; masks [V,H,W] float coverage (> 0.5 = object) or None.
    The masks are warped with the same displacement (bilinear, so edges become fractional) and are
    not changed by the boxes: a hallucination lies ON the object. With `boxes_on_object_only` the
    box centres are drawn on the warped mask. View v draws only from generators seeded by
    (config.seed, v, stream), so view v's corruption does not depend on how many views there are.
    """
    config = config or CorruptionConfig()
    images = np.asarray(images, np.float32)
    if images.ndim != 4:
        raise WarptexError(f"corrupt_views: expected images [V,H,W,C], got shape {images.shape}")
    v_count, h, w, _ = images.shape
    if masks is not None:
        masks = np.asarray(masks, np.float32)
        if masks.shape == images.shape[:3] + (1,):
            masks = masks[..., 0]
        if masks.shape != images.shape[:3]:
            raise WarptexError(f"corrupt_views: masks must be [V,H,W] = {images.shape[:3]}, "
                               f"got {masks.shape}")
    peak = config.peak_px(h, w)
    jitter = float(config.amplitude_jitter)
    if not 0.0 <= jitter <= 1.0:
        raise WarptexError(f"corrupt_views: amplitude_jitter must be in [0, 1], got {jitter}")

    corrupted = np.empty_like(images)
    out_masks = None if masks is None else np.empty_like(masks)
    displacements = np.zeros((v_count, h, w, 2), np.float32)
    box_masks = np.zeros((v_count, h, w), bool)
    views = []
    for v in range(v_count):
        erng = _view_rng(config.seed, v, 0)
        amplitude = float(peak * erng.uniform(1.0 - jitter, 1.0)) if jitter > 0 else peak
        u = elastic_displacement(h, w, amplitude, config.elastic_scale, erng)
        displacements[v] = u
        warped = apply_displacement(images[v], u) if amplitude > 0 else images[v].copy()
        view_mask = None
        if masks is not None:
            view_mask = apply_displacement(masks[v], u) if amplitude > 0 else masks[v].copy()
            out_masks[v] = view_mask
        place_on = view_mask if config.boxes_on_object_only else None
        boxes = random_boxes(h, w, config.box_count_range, config.box_size_range,
                             _view_rng(config.seed, v, 1), place_on)
        corrupted[v], box_masks[v] = draw_boxes(warped, boxes)
        magnitude = np.sqrt((u.astype(np.float64) ** 2).sum(-1))
        views.append({
            "view": v,
            "amplitude_px": amplitude,
            "max_displacement_px": float(magnitude.max()),
            "rms_displacement_px": float(np.sqrt((magnitude ** 2).mean())),
            "boxes": boxes,
            "box_fraction": float(box_masks[v].mean()),
        })
    cfg = asdict(config)
    cfg["box_count_range"] = list(config.box_count_range)
    cfg["box_size_range"] = list(config.box_size_range)
    record = {
        "config": cfg,
        "height": h,
        "width": w,
        "peak_px": peak,
        "convention": "corrupted(p) = image(p - u(p)); u = (u_x right, u_y down) pixels",
        "views": views,
    }
    return CorruptionResult(corrupted, out_masks, displacements, box_masks, record)
