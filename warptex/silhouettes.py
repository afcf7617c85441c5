"""Silhouettes as the reframing and the matte fit read them (warptex/reframe.py, warptex/matte.py):
per view its mass and first moment at full size (the centroid), its mismatch against the target
mattes, its share of background, and the image box-averaged down to at most SILHOUETTE_FIT_SIDE
a side for the outline fits. Built from host arrays (`of_arrays`, the reference) or on the device
(`of_device`, kernels/silhouette.py), where the full-size images never come back to the host: at
36 x 1024^2 those read-backs and the host's passes over them were seconds of a run's setup.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from .kernels import silhouette as kernels

SILHOUETTE_FIT_SIDE = 256
"""Pixels a side the outline fits work at (larger views are averaged down by a whole factor)."""


def shrink_factor(height: int, width: int) -> int:
    """The whole factor that brings a view to at most SILHOUETTE_FIT_SIDE a side."""
    return max(1, -(-max(height, width) // SILHOUETTE_FIT_SIDE))


def shrink(image: np.ndarray, factor: int) -> np.ndarray:
    """[H,W] -> [H // f, W // f] float64 box means (the rows and columns beyond a whole block go).
    A few global parameters of an outline need no more pixels (a 1024^2 view took 0.3 s a round at
    full size on two cores); blurs are then in those pixels."""
    a = np.asarray(image, np.float64)
    if factor == 1:
        return a
    h, w = a.shape[0] // factor, a.shape[1] // factor
    return a[:h * factor, :w * factor].reshape(h, factor, w, factor).mean((1, 3))


@dataclass
class Silhouettes:
    """V silhouettes (a rendering's coverage or the targets' mattes, [V,H,W] in [0, 1])."""

    shrunk: np.ndarray
    """[V,h,w] float64: each view's factor x factor box means."""
    factor: int
    mass: np.ndarray
    """[V] float64 sum of the silhouette."""
    moment: np.ndarray
    """[V,2] float64 sum of the silhouette times the pixel index (x, y)."""
    background: np.ndarray
    """[V] float64 share of the pixels below 0.5."""
    height: int
    width: int
    mismatch: np.ndarray | None = None
    """[V] float64 sum |silhouette - matte| against the mattes it was built with (None: none)."""

    def __len__(self) -> int:
        return len(self.mass)

    @classmethod
    def of_arrays(cls, images: np.ndarray, mattes: np.ndarray | None = None) -> "Silhouettes":
        """From host images [V,H,W] (and mattes [V,H,W], clipped to [0, 1]), a view per thread."""
        from .threads import in_threads

        images = np.asarray(images)
        V, H, W = images.shape
        f = shrink_factor(H, W)
        xs, ys = np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64)

        def one(v):
            a = np.asarray(images[v], np.float64)
            mismatch = np.abs(a - np.clip(np.asarray(mattes[v], np.float64), 0.0, 1.0)).sum() \
                if mattes is not None else 0.0
            return (shrink(a, f), a.sum(), np.array([a.sum(0) @ xs, a.sum(1) @ ys]),
                    float((images[v] < 0.5).mean()), mismatch)

        views = in_threads(one, V)
        return cls(np.stack([s[0] for s in views]), f, np.array([s[1] for s in views], np.float64),
                   np.array([s[2] for s in views], np.float64).reshape(V, 2),
                   np.array([s[3] for s in views], np.float64), H, W,
                   np.array([s[4] for s in views], np.float64) if mattes is not None else None)

    @classmethod
    def of_device(cls, image: wp.array, views: int, height: int, width: int,
                  mattes: wp.array | None = None) -> "Silhouettes":
        """From a flat device array [V*H*W] float32 (and mattes alike): three launches, and about
        (H + (H / f) (W / f)) * 8 bytes a view read back."""
        device = image.device
        rows = wp.empty(views * height * kernels.ROW_SUMS, dtype=wp.float64, device=device)
        wp.launch(kernels.silhouette_rows, dim=views * height, device=device,
                  inputs=[image, mattes if mattes is not None else image, int(mattes is not None), width],
                  outputs=[rows])
        f = shrink_factor(height, width)
        h, w = height // f, width // f
        small = wp.empty(views * h * w, dtype=wp.float64, device=device)
        wp.launch(kernels.shrink_views, dim=views * h * w, device=device,
                  inputs=[image, height, width, f, h, w], outputs=[small])
        r = rows.numpy().reshape(views, height, kernels.ROW_SUMS)
        ys = np.arange(height, dtype=np.float64)
        return cls(small.numpy().reshape(views, h, w), f, r[:, :, 0].sum(1),
                   np.stack([r[:, :, 1].sum(1), r[:, :, 0] @ ys], axis=1), r[:, :, 3].sum(1) / (height * width),
                   height, width, r[:, :, 2].sum(1) if mattes is not None else None)


def as_silhouettes(images, mattes=None) -> Silhouettes:
    """`images` itself if it is a Silhouettes, else its host summary (Silhouettes.of_arrays)."""
    return images if isinstance(images, Silhouettes) else Silhouettes.of_arrays(images, mattes)


def device_node_weights(coverage: wp.array, views: int, height: int, width: int, g: int) -> np.ndarray:
    """[V,g,g] the coverage (flat [V*H*W] on the device) each grid node gathers through its
    bilinear weights: reframe.node_weights without reading the coverage back."""
    from .deformation import _axis_weights

    ay, ax = _axis_weights(height, g), _axis_weights(width, g)
    seen = ay != 0
    first = np.where(seen.any(0), seen.argmax(0), 0).astype(np.int32)
    last = np.where(seen.any(0), height - seen[::-1].argmax(0), 0).astype(np.int32)
    device = coverage.device
    columns = wp.empty(views * g * width, dtype=wp.float64, device=device)
    wp.launch(kernels.node_weight_columns, dim=views * g * width, device=device,
              inputs=[coverage, wp.array(ay.reshape(-1), dtype=wp.float64, device=device),
                      wp.array(first, dtype=wp.int32, device=device), wp.array(last, dtype=wp.int32, device=device),
                      height, width, g], outputs=[columns])
    return np.einsum("viw,wj->vij", columns.numpy().reshape(views, g, width), ax)
