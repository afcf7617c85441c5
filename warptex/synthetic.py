"""The synthetic-corruption protocol (paper Sec. 4.3): ground truth exists, so quality is measurable.

Render the asset with its true textures; corrupt the targets (elastic deformation + opaque boxes);
start from a degraded texture; optimize; compare renders of the result with clean renders of the
truth on the training views and on held-out views.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .corrupt import CorruptionConfig, corrupt_views
from .metrics import evaluate_views, texture_psnr
from .textures import Textures


@dataclass
class DegradeConfig:
    """How the starting texture is made from the true one (stands in for the paper's rough
    DreamMat initial textures): blurred, then colour-shifted; or flat gray."""

    blur: float = 0.012
    """Gaussian blur sigma as a fraction of the texture side (3 texels at 256)."""
    gain: tuple[float, float, float] = (0.85, 0.95, 1.1)
    """Per-channel gain of the base colour."""
    offset: float = 0.04
    """Added to the base colour after the gain."""
    scalar_shift: float = 0.15
    """Roughness and metallic move this far toward 0.5."""
    flat: bool = False
    """Start from flat 0.5 gray maps instead."""
    maps: tuple[str, ...] = ("base_color", "roughness", "metallic")
    """Which maps are degraded (the others start at their true value)."""


def degrade_textures(true: Textures, config: DegradeConfig) -> Textures:
    """The documented degraded start: blur + colour shift (or flat gray)."""
    out = true.copy()
    for name in out.names():
        if name not in config.maps:
            continue
        lay = out.layouts[name]
        for m in range(len(lay.offsets)):
            img = out.image(name, m)
            if img is None:
                continue
            if config.flat:
                img[...] = 0.5
                continue
            sigma = config.blur * max(img.shape[:2])
            spatial = (sigma, sigma, 0) if img.ndim == 3 else (sigma, sigma)
            blurred = ndimage.gaussian_filter(img, spatial, mode="wrap")
            if name == "base_color":
                blurred = blurred * np.asarray(config.gain, np.float32) + config.offset
            else:
                blurred = blurred + config.scalar_shift * (0.5 - blurred)
            img[...] = np.clip(blurred, 0.0, 1.0)
    return out


@dataclass
class SyntheticCase:
    """One benchmark scene: cameras, clean and corrupted targets, true and starting textures."""

    renderer: object
    train: object  # Cameras
    heldout: object  # Cameras
    clean_train: np.ndarray  # [V,H,W,4]
    clean_heldout: np.ndarray
    targets: np.ndarray  # [V,H,W,3] corrupted
    masks: np.ndarray  # [V,H,W]
    true_textures: Textures
    start_textures: Textures
    corruption: dict = field(default_factory=dict)
    displacements: np.ndarray | None = None
    box_masks: np.ndarray | None = None
    island: np.ndarray | None = None  # [Ht,Wt] bool, texels inside material 0's UV islands


def make_case(renderer, views: int, resolution: int, heldout: int = 4, corruption: CorruptionConfig | None = None,
              degrade: DegradeConfig | None = None, seed: int = 0) -> SyntheticCase:
    """Cameras on a Fibonacci sphere (train) and seeded random cameras (held out)."""
    from .cameras import fibonacci_cameras, random_cameras

    scene = renderer.scene
    center, radius = scene.bounding_sphere()
    train = fibonacci_cameras(center, radius, views, resolution, resolution)
    held = random_cameras(center, radius, heldout, resolution, resolution, seed=seed + 101,
                          elevation_range_deg=(-40, 70))
    true = Textures.from_scene(scene)
    clean_train = renderer.render_numpy(train, true)
    clean_held = renderer.render_numpy(held, true)
    corruption = corruption or CorruptionConfig(seed=seed)
    corrupted = corrupt_views(clean_train[..., :3], clean_train[..., 3], corruption)
    start = degrade_textures(true, degrade or DegradeConfig())
    return SyntheticCase(renderer, train, held, clean_train, clean_held, corrupted.corrupted,
                         corrupted.masks, true, start, corrupted.record, corrupted.displacements,
                         corrupted.box_masks)


def evaluate(case: SyntheticCase, textures: Textures, renderer=None, with_flip: bool = True) -> dict:
    """Metrics of `textures` against the truth: training views, held-out views, texture space.

    `renderer` (default the case's) is the engine the result is judged in (the rendering gap).
    """
    renderer = renderer or case.renderer
    out = {}
    for split, cams, clean in (("train", case.train, case.clean_train), ("heldout", case.heldout, case.clean_heldout)):
        reference = clean if renderer is case.renderer else renderer.render_numpy(cams, case.true_textures)
        render = renderer.render_numpy(cams, textures)
        mask = reference[..., 3]
        metrics = evaluate_views(render[..., :3], reference[..., :3], mask, with_flip=with_flip)
        for key in ("psnr_masked", "psnr_full", "ssim_masked", "ssim_full", "flip_masked", "flip_full"):
            if with_flip or not key.startswith("flip"):
                out[f"{split}_{key}"] = metrics.get(key)
    if "base_color" in textures.names():
        a = textures.image("base_color", 0)
        b = case.true_textures.image("base_color", 0)
        if a is not None and b is not None:
            # Inside the UV islands only: gutter texels are never seen and never shown.
            if case.island is None:
                from .seams import island_mask

                case.island = island_mask(case.renderer.scene, 0, a.shape[0], a.shape[1], margin=0.0)
            out["texture_psnr"] = texture_psnr(a, b, valid=case.island)
    return out


__all__ = ["DegradeConfig", "SyntheticCase", "degrade_textures", "make_case", "evaluate"]
