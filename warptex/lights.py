"""Directional light rigs for the black-box shaders, and their Warp struct (`kernels.shading.LightRig`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import warp as wp

from warptex.kernels import shading


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


@dataclass
class LightRig:
    """Directional lights plus uniform ambient, world space, linear colors (Unity convention:
    a white Lambert surface facing a light of color c shows c)."""

    directions: np.ndarray  # [L, 3] float32, unit vectors from the surface TOWARDS each light
    colors: np.ndarray  # [L, 3] float32 linear rgb, intensity included
    ambient: np.ndarray  # [3] float32 linear rgb
    _warp: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.directions = np.asarray(self.directions, np.float32).reshape(-1, 3)
        norms = np.linalg.norm(self.directions, axis=1, keepdims=True)
        if np.any(norms == 0):
            raise ValueError("light directions must be non-zero")
        self.directions = (self.directions / norms).astype(np.float32)
        self.colors = np.asarray(self.colors, np.float32).reshape(-1, 3)
        if len(self.colors) != len(self.directions):
            raise ValueError(f"{len(self.directions)} light directions but {len(self.colors)} colors")
        self.ambient = np.asarray(self.ambient, np.float32).reshape(3)

    def __len__(self) -> int:
        return len(self.directions)

    def to_warp(self, device) -> shading.LightRig:
        """The `kernels.shading.LightRig` struct on `device` (cached per device; the struct holds
        its arrays). An empty rig gets one dummy light with count 0, as zero-size arrays are null."""
        key = str(device)
        if key not in self._warp:
            n = len(self)
            dirs = self.directions if n else np.zeros((1, 3), np.float32)
            cols = self.colors if n else np.zeros((1, 3), np.float32)
            s = shading.LightRig()
            s.directions = wp.array(dirs, dtype=wp.vec3, device=device)
            s.colors = wp.array(cols, dtype=wp.vec3, device=device)
            s.count = n
            s.ambient = wp.vec3(*self.ambient.tolist())
            self._warp[key] = s
        return self._warp[key]


def default_light_rig() -> LightRig:
    """Three-point studio rig for a y-up scene viewed from +z (the front), plus a soft ambient:

    key:  upper right front, warm, 1.0 intensity   direction towards light (0.5, 0.7, 0.5)
    fill: left, slightly low, cool, 0.35           (-0.7, 0.2, 0.45)
    rim:  behind and above, neutral, 0.6           (0.0, 0.55, -0.85)
    ambient: (0.18, 0.19, 0.21), a little blue like a sky
    The ambient term keeps surfaces facing away from every light from going black, so the image
    still depends on their texels (finite differences need that).
    """
    return LightRig(
        directions=np.stack([_unit((0.5, 0.7, 0.5)), _unit((-0.7, 0.2, 0.45)), _unit((0.0, 0.55, -0.85))]),
        colors=np.array([[1.0, 0.96, 0.9], [0.3, 0.35, 0.42], [0.6, 0.6, 0.6]], np.float32),
        ambient=np.array([0.18, 0.19, 0.21], np.float32),
    )
