"""What generative targets really do wrong, as seeded corruptions of clean renders (the quality
benchmark's cases, `warptex bench --suite misalign|hallucinate|colour`): a rigid shift per view
(resampled, or rendered through a moved camera), a view drawn zoomed or turned (rendered),
hallucinated regions covering a chosen fraction of the object (opaque boxes, or plausible
texture: another region of the same view pasted in), and whole-view colour casts (hue, exposure,
white balance). warptex/corrupt.py has the paper's protocol (elastic warp + boxes).
"""
from __future__ import annotations

import numpy as np

from .corrupt import apply_displacement
from .errors import WarptexError

HALLUCINATIONS = ("box", "paste")
COLOUR_SHIFTS = ("hue", "exposure", "white_balance")


def rigid_shift(height: int, width: int, shift_px: float, rng: np.random.Generator) -> np.ndarray:
    """[H,W,2] constant displacement of length `shift_px` in a random direction (corrupt.py's
    convention: content moves by +u)."""
    angle = rng.uniform(0.0, 2.0 * np.pi)
    u = np.array([np.cos(angle), np.sin(angle)], np.float32) * np.float32(shift_px)
    return np.broadcast_to(u, (height, width, 2)).astype(np.float32)


def shift_views(images: np.ndarray, masks: np.ndarray, shift_px: float, seed: int = 0):
    """Rigidly shift every view (images [V,H,W,C], masks [V,H,W]); returns (images, masks,
    displacements [V,H,W,2])."""
    out, out_masks = np.empty_like(images), np.empty_like(masks)
    disp = np.zeros(images.shape[:3] + (2,), np.float32)
    for v in range(len(images)):
        u = rigid_shift(images.shape[1], images.shape[2], shift_px, np.random.default_rng([seed, v, 7]))
        disp[v] = u
        out[v] = apply_displacement(images[v], u)
        out_masks[v] = apply_displacement(masks[v], u)
    return out, out_masks, disp


def shift_cameras(cameras, shift_px: float, seed: int = 0):
    """The same rigid shifts as `shift_views` (same draws), made by moving each camera's principal
    point instead of resampling its image: a render through the returned cameras is the view
    offset by u with no resampling blur (a generative target that is off by a few pixels is a
    sharp image, not a bilinear resample of one). Returns (cameras, displacements [V,H,W,2])."""
    H, W = cameras.height, cameras.width
    disp = np.stack([rigid_shift(H, W, shift_px, np.random.default_rng([seed, v, 7])) for v in range(len(cameras))])
    return cameras.shifted(disp[:, 0, 0]), disp  # content moves by +u: the principal point with it


FRAMINGS = ("zoom", "roll")


def frame_cameras(cameras, masks: np.ndarray, kind: str, px: float, seed: int = 0):
    """Each view drawn at another scale ('zoom') or turned in its image plane ('roll') about its
    principal point, rendered sharp through reframed cameras (Cameras.reframed), as a generative
    model that frames the object a little differently per view draws it. The object's farthest
    pixel (masks [V,H,W] > 0.5) moves by `px`, zooming in or out, turning either way, drawn per
    view. Returns (cameras, displacements [V,H,W,2], content moves by +u)."""
    if kind not in FRAMINGS:
        raise WarptexError(f"framing must be one of {', '.join(FRAMINGS)}, got {kind!r}")
    V, H, W = len(cameras), cameras.height, cameras.width
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    zoom, roll = np.ones(V), np.zeros(V)
    for v in range(V):
        on = np.asarray(masks[v]) > 0.5
        if not on.any():
            continue
        radius = np.sqrt((xs[on] - (cameras.cx[v] - 0.5)) ** 2 + (ys[on] - (cameras.cy[v] - 0.5)) ** 2).max()
        sign = 1.0 if np.random.default_rng([seed, v, 11]).uniform() < 0.5 else -1.0
        step = min(px / max(radius, 1.0), 1.0)
        if kind == "zoom":
            zoom[v] = 1.0 + sign * step
        else:
            roll[v] = sign * 2.0 * np.arcsin(0.5 * step)
    moved = cameras.reframed(zoom=zoom, roll=roll)
    A = cameras.image_map(moved)
    u = np.einsum("vij,hwj->vhwi", A[:, :, :2], np.stack([xs, ys], -1)) + A[:, None, None, :, 2]
    return moved, (u - np.stack([xs, ys], -1)[None]).astype(np.float32)


def hallucinate(image: np.ndarray, mask: np.ndarray, fraction: float, mode: str, rng: np.random.Generator,
                size_range: tuple[float, float] = (0.08, 0.2)):
    """Cover about `fraction` of the object's pixels (mask > 0.5) of one view [H,W,3] with
    hallucinations: random opaque boxes ('box') or patches of the same view copied from another
    place on the object ('paste': content that looks right, but is in the wrong place). Boxes are
    added until the fraction is reached. Returns (image, hallucinated [H,W] bool)."""
    if mode not in HALLUCINATIONS:
        raise WarptexError(f"hallucination mode must be one of {', '.join(HALLUCINATIONS)}, got {mode!r}")
    if not 0.0 <= fraction < 1.0:
        raise WarptexError(f"hallucinated fraction must be in [0, 1), got {fraction}")
    out = np.array(image, np.float32, copy=True)
    h, w = mask.shape
    covered = np.flatnonzero(mask.reshape(-1) > 0.5)
    painted = np.zeros((h, w), bool)
    if covered.size == 0 or fraction == 0:
        return out, painted
    side = min(h, w)
    for _ in range(10000):
        if (painted.reshape(-1)[covered]).mean() >= fraction:
            break
        bw = max(1, int(round(rng.uniform(*size_range) * side)))
        bh = max(1, int(round(rng.uniform(*size_range) * side)))
        c = int(covered[rng.integers(covered.size)])
        y0 = int(np.clip(c // w - bh // 2, 0, h - bh))
        x0 = int(np.clip(c % w - bw // 2, 0, w - bw))
        if mode == "box":
            out[y0:y0 + bh, x0:x0 + bw] = rng.uniform(0.0, 1.0, 3).astype(np.float32)
        else:
            s = int(covered[rng.integers(covered.size)])
            sy = int(np.clip(s // w - bh // 2, 0, h - bh))
            sx = int(np.clip(s % w - bw // 2, 0, w - bw))
            out[y0:y0 + bh, x0:x0 + bw] = image[sy:sy + bh, sx:sx + bw]
        painted[y0:y0 + bh, x0:x0 + bw] = True
    return out, painted


def colour_shift(image: np.ndarray, kind: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A whole-view colour cast of a linear RGB view [H,W,3]: a hue rotation about the grey axis
    (20-40 degrees), an exposure change (0.5-1 stop up or down) or a white-balance change
    (per-channel gains 0.75-1.25). Returns (image, the 3 x 3 matrix applied)."""
    if kind == "hue":
        angle = np.deg2rad(rng.uniform(20, 40)) * rng.choice([-1, 1])
        k = np.ones(3) / np.sqrt(3)
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        m = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx  # Rodrigues
    elif kind == "exposure":
        m = np.eye(3) * 2.0 ** (rng.uniform(0.5, 1.0) * rng.choice([-1, 1]))
    elif kind == "white_balance":
        m = np.diag(rng.uniform(0.75, 1.25, 3))
    else:
        raise WarptexError(f"colour shift must be one of {', '.join(COLOUR_SHIFTS)}, got {kind!r}")
    return np.clip(np.einsum("rc,hwc->hwr", m, image), 0.0, None).astype(np.float32), m.astype(np.float32)


__all__ = ["HALLUCINATIONS", "COLOUR_SHIFTS", "rigid_shift", "shift_views", "shift_cameras", "hallucinate", "colour_shift"]
