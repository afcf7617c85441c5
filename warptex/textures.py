"""The optimizable texture maps of a scene, packed per map kind into one flat float32 vector.

Packing every material's map of one kind into a single array lets a kernel launch cover all
materials at once; `MapLayout` says where each material's texels live (docs/architecture.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAP_NAMES = ("base_color", "roughness", "metallic", "emissive")
"""The optimizable maps (emissive only when asked for: OptimizeConfig.maps leaves it out)."""
FIXED_MAP_NAMES = ("normal", "occlusion")
"""Maps the engine samples but the optimizer never changes: they describe geometry and cavities,
which the targets cannot correct, and the exporter writes them back unchanged."""
MAP_CHANNELS = {"base_color": 3, "roughness": 1, "metallic": 1, "emissive": 3, "normal": 3, "occlusion": 1}
# Valid value range of each map, used to clamp after every optimizer update.
MAP_RANGE = {"base_color": (0.0, 1.0), "roughness": (0.0, 1.0), "metallic": (0.0, 1.0), "emissive": (0.0, 1.0)}
MAX_MIP_LEVELS = 14  # 8192^2 needs 14 levels


@dataclass
class MapLayout:
    """Where each material's map of one kind lives inside the packed flat vector.

    Texel (x, y), channel c of material m is `data[offsets[m] + (y * widths[m] + x) * channels + c]`.
    """

    name: str
    channels: int
    offsets: np.ndarray  # [M] int64, start in floats, -1 where the material has no such map
    widths: np.ndarray  # [M] int32, 0 where none
    heights: np.ndarray  # [M] int32, 0 where none
    size: int  # total floats

    @property
    def texel_count(self) -> int:
        return self.size // self.channels

    def has(self, material: int) -> bool:
        return bool(self.offsets[material] >= 0)


@dataclass
class MipLayout:
    """Mip chains of one map kind, all materials packed (level 0 of material m first, then 1, ...).

    Shared by the engine's texture sampling and the optimizer's mip-aware scatter so that both
    agree on where level l of material m lives.
    """

    channels: int
    level_offset: np.ndarray  # [M, MAX_MIP_LEVELS] int64 start in floats, -1 where absent
    level_width: np.ndarray  # [M, MAX_MIP_LEVELS] int32
    level_height: np.ndarray  # [M, MAX_MIP_LEVELS] int32
    levels: np.ndarray  # [M] int32, 0 where the material has no such map
    size: int  # total floats


def make_layout(name: str, shapes: list[tuple[int, int] | None]) -> MapLayout:
    """Layout for one map kind from each material's (height, width), None where it has none."""
    channels = MAP_CHANNELS[name]
    offsets = np.full(len(shapes), -1, np.int64)
    widths = np.zeros(len(shapes), np.int32)
    heights = np.zeros(len(shapes), np.int32)
    cursor = 0
    for m, shape in enumerate(shapes):
        if shape is None:
            continue
        h, w = int(shape[0]), int(shape[1])
        offsets[m], widths[m], heights[m] = cursor, w, h
        cursor += h * w * channels
    return MapLayout(name, channels, offsets, widths, heights, cursor)


def mip_layout(layout: MapLayout) -> MipLayout:
    """Full mip chains (2x2 box reduction, sizes halve rounding down, never below 1).

    Level-major: level 0 of every material first, laid out exactly as `layout` (so the flat map
    is the first `layout.size` floats of the chain), then level 1 of every material, and so on.
    """
    m_count = len(layout.offsets)
    off = np.full((m_count, MAX_MIP_LEVELS), -1, np.int64)
    wid = np.zeros((m_count, MAX_MIP_LEVELS), np.int32)
    hei = np.zeros((m_count, MAX_MIP_LEVELS), np.int32)
    levels = np.zeros(m_count, np.int32)
    for m in range(m_count):
        if layout.offsets[m] < 0:
            continue
        w, h = int(layout.widths[m]), int(layout.heights[m])
        level = 0
        while True:
            wid[m, level], hei[m, level] = w, h
            level += 1
            if (w == 1 and h == 1) or level == MAX_MIP_LEVELS:
                break
            w, h = max(w // 2, 1), max(h // 2, 1)
        levels[m] = level
    cursor = 0
    for level in range(MAX_MIP_LEVELS):
        for m in range(m_count):
            if level < levels[m]:
                off[m, level] = cursor
                cursor += int(wid[m, level]) * int(hei[m, level]) * layout.channels
    assert m_count == 0 or np.array_equal(np.where(levels > 0, off[:, 0], -1), layout.offsets)
    return MipLayout(layout.channels, off, wid, hei, levels, cursor)


class Textures:
    """Mapping map name -> flat float32 vector, with `layouts[name]` saying how it is packed."""

    def __init__(self, data: dict[str, np.ndarray], layouts: dict[str, MapLayout]):
        self.data = data
        self.layouts = layouts

    @classmethod
    def from_scene(cls, scene, names=MAP_NAMES) -> "Textures":
        """Pack every material's maps of `names` (default: the optimizable ones; linear float32)."""
        data, layouts = {}, {}
        for name in names:
            maps = [getattr(mat, name) for mat in scene.materials]
            layout = make_layout(name, [None if a is None else a.shape[:2] for a in maps])
            flat = np.zeros(layout.size, np.float32)
            for m, a in enumerate(maps):
                if a is not None:
                    o = layout.offsets[m]
                    flat[o : o + a.size] = np.asarray(a, np.float32).reshape(-1)
            data[name], layouts[name] = flat, layout
        return cls(data, layouts)

    def names(self) -> list[str]:
        """Map kinds that at least one material has."""
        return [n for n in self.layouts if self.layouts[n].size > 0]

    def image(self, name: str, material: int) -> np.ndarray | None:
        """Material's map as an image view [Ht, Wt, C] (C = 3) or [Ht, Wt] (C = 1)."""
        lay = self.layouts[name]
        if lay.offsets[material] < 0:
            return None
        o, w, h = lay.offsets[material], lay.widths[material], lay.heights[material]
        a = self.data[name][o : o + w * h * lay.channels]
        return a.reshape(h, w, lay.channels) if lay.channels > 1 else a.reshape(h, w)

    def __repr__(self) -> str:
        # Short on purpose: the maps are megabytes of floats.
        parts = []
        for name in self.names():
            lay = self.layouts[name]
            sizes = [f"{lay.widths[m]}x{lay.heights[m]}" for m in range(len(lay.offsets)) if lay.has(m)]
            parts.append(f"{name} {'+'.join(sizes)}")
        total = sum(int(np.asarray(v).nbytes) for v in self.data.values())
        return f"Textures({', '.join(parts) or 'no maps'}; {total / 2**20:.1f} MiB)"

    def copy(self) -> "Textures":
        return Textures({k: v.copy() for k, v in self.data.items()}, self.layouts)

    def to_scene(self, scene) -> None:
        """Write the maps back into the scene's materials (copies)."""
        for name in self.layouts:
            for m, mat in enumerate(scene.materials):
                img = self.image(name, m)
                if img is not None:
                    setattr(mat, name, img.copy())

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def __contains__(self, name: str) -> bool:
        return name in self.data

    def keys(self):
        return self.data.keys()

    def items(self):
        return self.data.items()
