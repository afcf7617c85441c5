"""Image and texture quality metrics for the synthetic-corruption evaluation (paper Sec. 4.3):
PSNR, SSIM and FLIP (the perceptual metric we ship in place of the paper's LPIPS, which needs a
neural network), each over the whole image and over the object mask.

Inputs are linear float images, [H,W,C] or [V,H,W,C]. By default (`space="srgb"`) they are
clipped to [0,1] and sRGB-encoded first, because that is what people look at and what published
numbers are computed on; `space="linear"` compares the values as given. Over several views every
metric is the mean of the per-view values (not one value of the pooled pixels), so each view
counts equally whatever its mask covers. A mask selects pixels with mask > 0.5; views whose mask
selects nothing are left out of the mean.
"""
from __future__ import annotations

import warnings

import numpy as np

from .errors import WarptexError
from .imageio import linear_to_srgb as _encode

SPACES = ("srgb", "linear")
# Wang et al. 2004 SSIM (11x11 gaussian window, sigma 1.5, population covariances): the variant
# most image-quality papers report, rather than skimage's default 7x7 uniform window.
_SSIM_OPTIONS = {"gaussian_weights": True, "sigma": 1.5, "use_sample_covariance": False}


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """sRGB encoding of linear values clipped to [0,1] (what a display shows); float32."""
    return _encode(np.clip(np.asarray(x, np.float32), 0.0, 1.0))


def _prepare(a, b, mask, space: str, name: str):
    """Both images as [V,H,W,C] float64 in the metric's space, and the mask as [V,H,W] bool."""
    if space not in SPACES:
        raise WarptexError(f"{name}: space must be one of {SPACES}, got {space!r}")
    a = np.asarray(a)
    b = np.asarray(b)
    if a.shape != b.shape:
        raise WarptexError(f"{name}: image shapes differ: {a.shape} vs {b.shape}")
    if a.ndim == 2:
        a, b = a[..., None], b[..., None]
    if a.ndim == 3:
        a, b = a[None], b[None]
    if a.ndim != 4:
        raise WarptexError(f"{name}: expected [H,W,C] or [V,H,W,C] images, got shape {a.shape}")
    if space == "srgb":
        a, b = linear_to_srgb(a), linear_to_srgb(b)
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    if mask is not None:
        m = np.asarray(mask)
        if m.ndim == a.ndim and m.shape[-1] == 1:
            m = m[..., 0]
        if m.ndim == 2:
            m = m[None]
        if m.shape != a.shape[:3]:
            raise WarptexError(f"{name}: mask must be [H,W] or [V,H,W] matching images "
                               f"{a.shape[:3]}, got {np.asarray(mask).shape}")
        mask = m > 0.5
    return a, b, mask


def _mean_over_views(values: list[float], name: str) -> float:
    if not values:
        raise WarptexError(f"{name}: the mask selects no pixel in any view")
    return float(np.mean(values))


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None, data_range: float = 1.0,
         space: str = "srgb") -> float:
    """Peak signal-to-noise ratio in dB, mean over views of 10 log10(data_range^2 / MSE).

    a, b: [H,W,C] or [V,H,W,C] float linear. mask: [H,W] or [V,H,W]; the MSE then runs over the
    pixels with mask > 0.5 and all their channels. Identical images give inf.
    """
    a, b, mask = _prepare(a, b, mask, space, "psnr")
    return _psnr_of(a, b, mask, data_range)


def _psnr_of(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None, data_range: float) -> float:
    """`psnr` of prepared images [V,H,W,C] and mask [V,H,W] bool (or None)."""
    values = []
    for v in range(len(a)):
        sq = (a[v] - b[v]) ** 2
        if mask is not None:
            if not mask[v].any():
                continue
            sq = sq[mask[v]]
        mse = float(sq.mean())
        values.append(np.inf if mse == 0 else 10.0 * np.log10(data_range ** 2 / mse))
    return _mean_over_views(values, "psnr")


def _ssim_maps(a: np.ndarray, b: np.ndarray, data_range: float) -> list[np.ndarray]:
    """Each view's SSIM map [H,W,C] of prepared images [V,H,W,C] (or sequences of [H,W,C]), the
    views in threads."""
    from skimage.metrics import structural_similarity

    from .threads import in_threads

    height, width = np.shape(a[0])[:2]
    if min(height, width) < 11:
        raise WarptexError(f"ssim: images must be at least 11x11, got {height}x{width}")

    def one(v):
        return structural_similarity(a[v], b[v], channel_axis=-1, data_range=data_range,
                                     full=True, **_SSIM_OPTIONS)[1]

    return in_threads(one, len(a))


def _ssim_of_maps(maps: list[np.ndarray], mask: np.ndarray | None) -> float:
    pad = 5  # (window 11 - 1) / 2, the border skimage leaves out of its mean
    values = []
    for v, smap in enumerate(maps):
        if mask is None:
            values.append(float(smap[pad:-pad, pad:-pad].mean()))
            continue
        inner = np.zeros_like(mask[v])
        inner[pad:-pad, pad:-pad] = mask[v][pad:-pad, pad:-pad]
        if inner.any():
            values.append(float(smap[inner].mean()))
    return _mean_over_views(values, "ssim")


def ssim(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None, data_range: float = 1.0,
         space: str = "srgb") -> float:
    """Structural similarity, mean over views (skimage, Wang et al. gaussian 11x11 window).

    a, b: [H,W,C] or [V,H,W,C] float linear, each side at least 11 pixels. Unmasked: skimage's mean
    SSIM (the map without a 5-pixel border where the window leaves the image). Masked: mean of the
    same border-free SSIM map over pixels with mask > 0.5 and all channels, so an all-ones mask
    gives exactly the unmasked value.
    """
    a, b, mask = _prepare(a, b, mask, space, "ssim")
    return _ssim_of_maps(_ssim_maps(a, b, data_range), mask)


def _flip_module():
    try:
        import flip_evaluator
    except ImportError:
        warnings.warn("flip_evaluator is not installed; FLIP is skipped "
                      "(pip install flip-evaluator)", stacklevel=3)
        return None
    return flip_evaluator


def _flip_maps(module, a: np.ndarray, b: np.ndarray, mask: np.ndarray | None) -> list:
    """Each view's FLIP error map [H,W] (None where the mask selects nothing) of prepared images.

    One view at a time: flip_evaluator already spreads one image over every core.
    """
    channels = a.shape[-1]
    if channels == 1:
        a, b = np.repeat(a, 3, -1), np.repeat(b, 3, -1)
    elif channels >= 3:
        a, b = a[..., :3], b[..., :3]
    else:
        raise WarptexError(f"flip: expected 1 or >= 3 channels, got {channels}")
    maps = []
    for v in range(a.shape[0]):
        if mask is not None and not mask[v].any():
            maps.append(None)
            continue
        error_map, _, _ = module.evaluate(np.ascontiguousarray(b[v], np.float32),
                                          np.ascontiguousarray(a[v], np.float32), "LDR",
                                          inputsRGB=True, applyMagma=False, computeMeanError=False)
        maps.append(np.asarray(error_map, np.float64).reshape(a.shape[1:3]))
    return maps


def _flip_of_maps(maps: list, mask: np.ndarray | None) -> float:
    values = [float(m.mean() if mask is None else m[mask[v]].mean())
              for v, m in enumerate(maps) if m is not None and (mask is None or mask[v].any())]
    return _mean_over_views(values, "flip")


def flip(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    """LDR-FLIP error (0 = identical, up to 1), mean over views of the error map's (masked) mean.

    a is the test image, b the reference: [H,W,C] or [V,H,W,C] float linear with C = 1 (replicated
    to grey) or C >= 3 (first three channels). FLIP's LDR mode expects sRGB in [0,1], so the images
    are clipped and sRGB-encoded; default viewing conditions (67 pixels per degree). Returns None,
    with a warning, when flip_evaluator is not importable.
    """
    module = _flip_module()
    if module is None:
        return None
    a, b, mask = _prepare(a, b, mask, "srgb", "flip")
    return _flip_of_maps(_flip_maps(module, a, b, mask), mask)


def texture_psnr(a: np.ndarray, b: np.ndarray, valid: np.ndarray | None = None,
                 data_range: float = 1.0, space: str = "srgb") -> float:
    """PSNR in dB between two texture maps [Ht,Wt,C] (or [Ht,Wt]) float linear.

    valid: [Ht,Wt], > 0.5 marks texels that count (inside UV islands, seen by some view). The
    default sRGB space suits base colour; pass space="linear" for roughness and metallic, which
    are data, not colour.
    """
    a, b = np.asarray(a), np.asarray(b)
    if a.ndim not in (2, 3):
        raise WarptexError(f"texture_psnr: expected a texture [Ht,Wt,C] or [Ht,Wt], got {a.shape}")
    return psnr(a, b, valid, data_range=data_range, space=space)


def evaluate_views(renders: np.ndarray, references: np.ndarray, masks: np.ndarray,
                   space: str = "srgb", with_flip: bool = True) -> dict:
    """All image metrics of renders against clean references, over the mask and the whole image.

    renders, references: [V,H,W,C] float linear, C >= 3 (only RGB is compared, so the [V,H,W,4]
    output of `Renderer.render_numpy` may be passed directly). masks: [V,H,W] object coverage.
    Returns {"psnr_masked", "psnr_full", "ssim_masked", "ssim_full", "flip_masked", "flip_full",
    "views"}; the FLIP entries are None when flip_evaluator is missing or with_flip is off (FLIP
    runs on the CPU: 1 s per 12 x 128^2 here, more than the optimization itself on a GPU).
    """
    renders = np.asarray(renders)
    references = np.asarray(references)
    if renders.ndim != 4 or renders.shape[-1] < 3:
        raise WarptexError(f"evaluate_views: expected renders [V,H,W,>=3], got {renders.shape}")
    if references.shape[:3] != renders.shape[:3] or references.shape[-1] < 3:
        raise WarptexError(f"evaluate_views: references {references.shape} do not match renders "
                           f"{renders.shape}")
    a, b = renders[..., :3], references[..., :3]
    result = {"views": int(a.shape[0])}
    # The images are encoded once, and each view's SSIM and FLIP map computed once and read both
    # ways: at the paper's 36 x 1024^2 the metrics had taken longer than the optimization they judge.
    pa, pb, pmask = _prepare(a, b, masks, space, "evaluate_views")
    result["psnr_masked"] = _psnr_of(pa, pb, pmask, 1.0)
    result["psnr_full"] = _psnr_of(pa, pb, None, 1.0)
    smaps = _ssim_maps(pa, pb, 1.0)
    result["ssim_masked"] = _ssim_of_maps(smaps, pmask)
    result["ssim_full"] = _ssim_of_maps(smaps, None)
    module = _flip_module() if with_flip else None
    if module is None:
        result["flip_masked"] = result["flip_full"] = None
    else:
        fa, fb, fmask = (pa, pb, pmask) if space == "srgb" else _prepare(a, b, masks, "srgb", "flip")
        fmaps = _flip_maps(module, fa, fb, None)
        result["flip_masked"] = _flip_of_maps(fmaps, fmask)
        result["flip_full"] = _flip_of_maps(fmaps, None)
    return result
