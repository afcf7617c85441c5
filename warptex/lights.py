"""Light rigs for the black-box shaders: directional lights, ambient and an environment for
image-based lighting (equirectangular HDR or the bundled studio), and their Warp structs
(`kernels.shading.LightRig`, `kernels.environment.Environment`). The environment's tables (SH9
irradiance, GGX-prefiltered radiance levels, split-sum BRDF table) are built here once, on the host.
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import warp as wp

from warptex.errors import WarptexError
from warptex.kernels import environment as env_kernels
from warptex.kernels import shading

SPECULAR_LEVELS = 6
"""Prefiltered radiance levels: perceptual roughness 0, 0.2, ..., 1.0 (level 0: the environment)."""
LEVEL_SIZES = ((128, 256), (32, 64), (16, 32), (16, 32), (8, 16), (8, 16))
"""(height, width) of each level: rough lobes are smooth, so coarse levels lose nothing."""
FILTER_SOURCE_SIZE = (64, 128)
"""(height, width) the environment is box-reduced to before the GGX convolution of levels 1..."""
BRDF_TABLE_SIZE = 32
BRDF_TABLE_SAMPLES = 512
ENV_NAMES = ("studio", "none")
DEFAULT_ENVIRONMENT = "studio"
"""Metals reflect their surroundings: with point lights and an ambient term alone a metallic asset
renders nearly black, so the engines light with an environment unless told `none`."""


# --- equirectangular geometry and the host-side tables ------------------------------------------

def equirect_directions(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(unit directions [H, W, 3], solid angles [H, W]) of the texel centres of an equirectangular
    image, y up: u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi (kernels.environment.equirect_uv)."""
    phi = ((np.arange(width) + 0.5) / width - 0.5) * 2.0 * np.pi
    theta = (np.arange(height) + 0.5) / height * np.pi
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    d = np.stack([st * np.sin(phi)[None], np.broadcast_to(ct, (height, width)), -st * np.cos(phi)[None]], axis=2)
    solid = np.broadcast_to((2.0 * np.pi / width) * (np.pi / height) * st, (height, width))
    return d, np.ascontiguousarray(solid)


def sh9_basis(d: np.ndarray) -> np.ndarray:
    """Real SH basis Y_0..Y_8 of unit directions [..., 3] -> [..., 9] (kernels.environment.sh9_irradiance)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([
        np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
        1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3.0 * z * z - 1.0), 1.092548 * x * z,
        0.546274 * (x * x - y * y),
    ], axis=-1)


SH_BAND_WEIGHTS = np.array([1.0, 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.25, 0.25, 0.25, 0.25, 0.25])
"""Lambert's cosine lobe per SH band divided by pi (Ramamoorthi and Hanrahan 2001: A_l / pi)."""


def sh9_irradiance_coefficients(radiance: np.ndarray) -> np.ndarray:
    """[9, 3] coefficients c with irradiance(n) / pi = sum_i c_i Y_i(n) for an equirect [H, W, 3]."""
    d, solid = equirect_directions(*radiance.shape[:2])
    basis = sh9_basis(d) * solid[..., None]  # [H, W, 9]
    coeffs = np.einsum("hwk,hwc->kc", basis, radiance.astype(np.float64))
    return coeffs * SH_BAND_WEIGHTS[:, None]


def box_reduce(img: np.ndarray, height: int, width: int) -> np.ndarray:
    """Area-average an image [H, W, C] down to [height, width] (H, W multiples of them), or
    bilinearly resize it when they are not."""
    h, w = img.shape[:2]
    if h % height == 0 and w % width == 0:
        return img.reshape(height, h // height, width, w // width, -1).mean(axis=(1, 3))
    from .scene import resize_map

    return resize_map(img.astype(np.float32), height, width).astype(np.float64)


def prefilter_ggx(source: np.ndarray, perceptual_roughness: float, height: int, width: int) -> np.ndarray:
    """The split-sum prefiltered radiance [height, width, 3] of an equirect `source` [h, w, 3]:
    out(r) = sum_j L_j D(r.h_j) max(r.l_j, 0) dw_j / sum_j D(r.h_j) max(r.l_j, 0) dw_j, with n = v = r
    (Karis 2013), h_j = normalize(l_j + r), D = GGX of alpha = roughness^2; brute force over texels."""
    src_d, src_w = equirect_directions(*source.shape[:2])
    src_d = src_d.reshape(-1, 3)
    src_w = src_w.reshape(-1)
    src_l = source.reshape(-1, 3).astype(np.float64)
    out_d = equirect_directions(height, width)[0].reshape(-1, 3)
    a2 = max(perceptual_roughness, 1e-3) ** 4
    out = np.empty((len(out_d), 3))
    for start in range(0, len(out_d), 256):
        r = out_d[start : start + 256]
        rl = r @ src_d.T  # [n, S]
        # |l + r| = sqrt(2 + 2 r.l); r.h = (1 + r.l) / |l + r| = sqrt((1 + r.l) / 2)
        rh2 = np.clip(0.5 * (1.0 + rl), 0.0, 1.0)
        dd = rh2 * (a2 - 1.0) + 1.0
        weight = a2 / (np.pi * dd * dd) * np.maximum(rl, 0.0) * src_w[None]
        out[start : start + 256] = (weight @ src_l) / np.maximum(weight.sum(axis=1, keepdims=True), 1e-30)
    return out.reshape(height, width, 3)


@functools.lru_cache(maxsize=4)
def split_sum_table(size: int = BRDF_TABLE_SIZE, samples: int = BRDF_TABLE_SAMPLES) -> np.ndarray:
    """[size, size, 2] (A, B) of the split sum, row = perceptual roughness i / (size - 1), column
    = n.v = j / (size - 1): the GGX / height-correlated Smith specular of F0 integrates to
    F0 * A + B under a white environment. GGX importance sampling on a Hammersley set (fixed, so
    the table is the same every run)."""
    i = np.arange(samples)
    bits = i.astype(np.uint32)
    bits = ((bits << 16) | (bits >> 16)) & 0xFFFFFFFF
    bits = ((bits & 0x55555555) << 1) | ((bits & 0xAAAAAAAA) >> 1)
    bits = ((bits & 0x33333333) << 2) | ((bits & 0xCCCCCCCC) >> 2)
    bits = ((bits & 0x0F0F0F0F) << 4) | ((bits & 0xF0F0F0F0) >> 4)
    bits = ((bits & 0x00FF00FF) << 8) | ((bits & 0xFF00FF00) >> 8)
    xi1 = (i + 0.5) / samples
    xi2 = bits.astype(np.float64) / 2.0**32
    grid = np.arange(size) / (size - 1)
    table = np.zeros((size, size, 2))
    for row, pr in enumerate(grid):
        a2 = max(pr, 1e-4) ** 4
        cos_h = np.sqrt((1.0 - xi1) / (1.0 + (a2 - 1.0) * xi1))
        sin_h = np.sqrt(1.0 - cos_h * cos_h)
        phi = 2.0 * np.pi * xi2
        h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
        for col, nv in enumerate(grid):
            nv = max(nv, 1e-4)
            v = np.array([np.sqrt(1.0 - nv * nv), 0.0, nv])
            vh = h @ v
            l_z = 2.0 * vh * h[:, 2] - v[2]
            nl, nh = np.maximum(l_z, 0.0), h[:, 2]
            ok = (nl > 0) & (vh > 0)
            vis = 0.5 / (nl * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2))
            g_vis = np.where(ok, 4.0 * vis * nl * vh / np.maximum(nh, 1e-12), 0.0)
            fc = (1.0 - np.clip(vh, 0.0, 1.0)) ** 5
            table[row, col] = [np.mean((1.0 - fc) * g_vis), np.mean(fc * g_vis)]
    return table.astype(np.float32)


@dataclass
class Environment:
    """Distant lighting from an equirectangular image (y up, linear rgb radiance), scaled by
    `intensity`. `load_environment` reads files and builds the bundled studio."""

    radiance: np.ndarray  # [H, W, 3] float32 linear, the image as loaded
    intensity: float = 1.0
    name: str = "environment"
    _tables: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.radiance = np.asarray(self.radiance, np.float32)
        if self.radiance.ndim != 3 or self.radiance.shape[2] != 3 or min(self.radiance.shape[:2]) < 1:
            raise ValueError(f"environment radiance must be [H, W, 3], got {self.radiance.shape}")
        self.intensity = float(self.intensity)

    def _levels(self) -> list[np.ndarray]:
        """The prefiltered radiance levels (without intensity), built once."""
        if "levels" not in self._tables:
            h, w = LEVEL_SIZES[0]
            base = box_reduce(self.radiance, h, w) if self.radiance.shape[:2] != (h, w) else self.radiance
            sh, sw = FILTER_SOURCE_SIZE
            source = box_reduce(base, sh, sw)
            levels = [np.asarray(base, np.float64)]
            for i in range(1, SPECULAR_LEVELS):
                levels.append(prefilter_ggx(source, i / (SPECULAR_LEVELS - 1), *LEVEL_SIZES[i]))
            self._tables["levels"] = levels
            self._tables["sh"] = sh9_irradiance_coefficients(source)
        return self._tables["levels"]

    def tables(self) -> dict:
        """The numpy tables the kernels read, intensity applied: sh [9, 3], levels (list of
        [h, w, 3]), brdf [S, S, 2] (see kernels.environment.Environment)."""
        levels = self._levels()
        k = self.intensity
        return {"sh": self._tables["sh"] * k, "levels": [lv * k for lv in levels], "brdf": split_sum_table()}

    def to_warp(self, device) -> env_kernels.Environment:
        """The `kernels.environment.Environment` struct on `device`."""
        t = self.tables()
        flat = np.concatenate([lv.reshape(-1) for lv in t["levels"]]).astype(np.float32)
        sizes = np.array([lv.shape[:2] for lv in t["levels"]], np.int32)
        offsets = np.concatenate([[0], np.cumsum(sizes[:, 0] * sizes[:, 1] * 3)[:-1]]).astype(np.int32)
        e = env_kernels.Environment()
        e.sh = wp.array(t["sh"].astype(np.float32), dtype=wp.vec3, device=device)
        e.radiance = wp.array(flat, dtype=float, device=device)
        e.level_offset = wp.array(offsets, dtype=wp.int32, device=device)
        e.level_width = wp.array(sizes[:, 1].copy(), dtype=wp.int32, device=device)
        e.level_height = wp.array(sizes[:, 0].copy(), dtype=wp.int32, device=device)
        e.levels = len(t["levels"])
        e.brdf = wp.array(t["brdf"].reshape(-1, 2), dtype=wp.vec2, device=device)
        e.brdf_size = t["brdf"].shape[0]
        return e


def no_environment(device) -> env_kernels.Environment:
    """An Environment struct with levels = 0 (zero-size arrays are null, so one dummy entry each)."""
    e = env_kernels.Environment()
    e.sh = wp.zeros(9, dtype=wp.vec3, device=device)
    e.radiance = wp.zeros(3, dtype=float, device=device)
    one = np.ones(1, np.int32)
    e.level_offset = wp.zeros(1, dtype=wp.int32, device=device)
    e.level_width = wp.array(one, dtype=wp.int32, device=device)
    e.level_height = wp.array(one, dtype=wp.int32, device=device)
    e.levels = 0
    e.brdf = wp.zeros(4, dtype=wp.vec2, device=device)
    e.brdf_size = 2
    return e


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _softbox(d: np.ndarray, toward, half_angle_deg: float, color) -> np.ndarray:
    """Radiance of a round softbox centred on `toward` with a soft 2-degree edge."""
    toward = np.asarray(toward, np.float64)
    toward = toward / np.linalg.norm(toward)
    cos_edge = np.cos(np.radians(half_angle_deg))
    cos_soft = np.cos(np.radians(half_angle_deg + 2.0))
    return _smoothstep(cos_soft, cos_edge, d @ toward)[..., None] * np.asarray(color, np.float64)


@functools.lru_cache(maxsize=1)
def _studio_radiance() -> np.ndarray:
    h, w = LEVEL_SIZES[0]
    d = equirect_directions(h, w)[0]
    y = d[..., 1:2]
    # a grey studio: darker floor, brighter ceiling, a soft horizon band
    floor = np.array([0.25, 0.24, 0.23])
    wall = np.array([0.62, 0.62, 0.64])
    ceiling = np.array([0.85, 0.88, 0.95])
    up = _smoothstep(0.0, 0.8, y)
    down = _smoothstep(0.0, -0.25, y)
    base = wall + (ceiling - wall) * up + (floor - wall) * down
    lights = (
        _softbox(d, (0.5, 0.7, 0.5), 14.0, (8.0, 7.7, 7.2))  # key, where the point rig's key light is
        + _softbox(d, (-0.7, 0.2, 0.45), 18.0, (2.0, 2.3, 2.7))  # fill
        + _softbox(d, (0.0, 0.55, -0.85), 10.0, (4.5, 4.5, 4.5))  # rim
    )
    return (base + lights).astype(np.float32)


def studio_environment(intensity: float = 1.0) -> Environment:
    """The bundled procedural studio (256 x 128 equirect, y up, the asset seen from +z): grey
    floor (0.25) / walls (0.62) / ceiling (0.9) and three round softboxes where the point rig's
    key, fill and rim lights are (radiance 8, 2.3, 4.5), so metals reflect light from every
    direction and show highlights where the lights are. A white Lambert surface facing the key
    shows about 1.4, one facing the floor about 0.4."""
    env = _studio_cache()
    return Environment(env.radiance, intensity, "studio") if intensity != 1.0 else env


@functools.lru_cache(maxsize=1)
def _studio_cache() -> Environment:
    # one instance per process, so its prefiltered tables are built once (about a second)
    return Environment(_studio_radiance(), 1.0, "studio")


def read_environment_image(path: str | os.PathLike) -> np.ndarray:
    """An equirectangular HDR file (.exr or Radiance .hdr) -> float32 [H, W, 3] linear radiance.
    Raises WarptexError naming the file for an unreadable image, NaN / negative values or a
    size that is not an equirect's 2:1."""
    from .imageio import read_image
    from .radiance_hdr import read_hdr

    p = Path(path)
    if not p.exists():
        raise WarptexError("file not found", path)
    if p.suffix.lower() == ".hdr":
        img = read_hdr(p)
    elif p.suffix.lower() == ".exr":
        img = read_image(p)
    else:
        raise WarptexError("environment must be an equirectangular .exr or .hdr image (or 'studio', 'none')", path)
    if img.shape[2] in (1, 2):
        img = np.repeat(img[:, :, :1], 3, axis=2)
    img = np.ascontiguousarray(img[:, :, :3], np.float32)
    if not np.all(np.isfinite(img)):
        raise WarptexError("environment image contains NaN or infinite values", path)
    if (img < 0).any():
        raise WarptexError("environment image has negative radiance", path)
    h, w = img.shape[:2]
    if w != 2 * h:
        raise WarptexError(f"environment image is {w}x{h}; an equirectangular map is twice as wide as high", path)
    return img


def load_environment(spec, intensity: float = 1.0) -> Environment | None:
    """`spec`: "studio", "none" (-> None), a path to an equirectangular .exr / .hdr, or an
    Environment (its intensity is replaced when `intensity` differs from 1)."""
    if not (np.isfinite(intensity) and intensity >= 0):
        raise WarptexError(f"environment intensity must be a finite number >= 0, got {intensity}")
    if spec is None or (isinstance(spec, str) and spec == "none"):
        return None
    if isinstance(spec, Environment):
        return spec if intensity == 1.0 else Environment(spec.radiance, spec.intensity * intensity, spec.name)
    if isinstance(spec, str) and spec == "studio":
        return studio_environment(intensity)
    return Environment(read_environment_image(spec), intensity, Path(spec).name)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


@dataclass
class LightRig:
    """Directional lights plus uniform ambient plus an optional environment, world space, linear
    colors (Unity convention: a white Lambert surface facing a light of color c shows c, and one
    under a uniform environment of radiance L shows L)."""

    directions: np.ndarray  # [L, 3] float32, unit vectors from the surface TOWARDS each light
    colors: np.ndarray  # [L, 3] float32 linear rgb, intensity included
    ambient: np.ndarray  # [3] float32 linear rgb
    environment: Environment | None = None  # image-based lighting, added to the ambient term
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
            s.environment = self.environment.to_warp(device) if self.environment is not None else no_environment(device)
            self._warp[key] = s
        return self._warp[key]


def default_light_rig(environment=DEFAULT_ENVIRONMENT, environment_intensity: float = 1.0) -> LightRig:
    """The engines' default lighting for a y-up scene viewed from +z (the front).

    environment: "studio" (default), an .exr / .hdr path or an Environment, times
    `environment_intensity`: image-based lighting alone (the studio's softboxes sit where the
    point rig's lights are); "none": the three-point rig plus a uniform ambient:

    key:  upper right front, warm, 1.0 intensity   direction towards light (0.5, 0.7, 0.5)
    fill: left, slightly low, cool, 0.35           (-0.7, 0.2, 0.45)
    rim:  behind and above, neutral, 0.6           (0.0, 0.55, -0.85)
    ambient: (0.18, 0.19, 0.21), a little blue like a sky
    The indirect term keeps surfaces facing away from every light from going black, so the image
    still depends on their texels (finite differences need that).
    """
    env = load_environment(environment, environment_intensity)
    if env is not None:
        return LightRig(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros(3, np.float32),
                        environment=env)
    return LightRig(
        directions=np.stack([_unit((0.5, 0.7, 0.5)), _unit((-0.7, 0.2, 0.45)), _unit((0.0, 0.55, -0.85))]),
        colors=np.array([[1.0, 0.96, 0.9], [0.3, 0.35, 0.42], [0.6, 0.6, 0.6]], np.float32),
        ambient=np.array([0.18, 0.19, 0.21], np.float32),
    )
