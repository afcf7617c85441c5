"""Numpy reference of kernels/matte.py: the matte's edge moved by the exact distance transform."""
import numpy as np
from scipy.ndimage import distance_transform_edt


def move_mask_edge(masks: np.ndarray, grow: float, radius: int) -> np.ndarray:
    """masks [V,H,W] -> the same with the edge moved `grow` pixels outward (kernels/matte.py):
    the distance to the nearest pixel of the other side (capped at radius) minus half a pixel,
    negative inside, then clip(0.5 + grow - d, 0, 1)."""
    out = np.zeros(masks.shape, np.float64)
    cap = float(radius)
    for v, m in enumerate(np.asarray(masks) > 0.5):
        # distance_transform_edt: distance of each nonzero pixel to the nearest zero one. Frame
        # edges are not "the other side" (the kernel's window skips pixels outside the image).
        d_in = distance_transform_edt(m) if (~m).any() else np.full(m.shape, cap)
        d_out = distance_transform_edt(~m) if m.any() else np.full(m.shape, cap)
        d = np.where(m, np.minimum(d_in, cap), np.minimum(d_out, cap)) - 0.5
        signed = np.where(m, -d, d)
        out[v] = np.clip(0.5 + grow - signed, 0.0, 1.0)
    return out.astype(np.float32)


def cut_rgba(image: np.ndarray, matte: np.ndarray) -> np.ndarray:
    """[..., 4] image times the matte [...] (kernels/matte.cut_rgba)."""
    return (np.asarray(image, np.float32) * np.asarray(matte, np.float32)[..., None]).astype(np.float32)
