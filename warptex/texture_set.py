"""Device-side mip chains of one map kind: owns the arrays behind a `kernels.sampling.TextureSet`."""
from __future__ import annotations

import numpy as np
import warp as wp

from warptex.kernels.sampling import MIP_GROUP_SOURCE_TEXELS, MIP_LEVELS_PER_LAUNCH, TextureSet, build_mip_levels
from warptex.textures import MapLayout, mip_layout


class MipTables:
    """Device copies of a map's mip tables (`mip_layout`), shared by the engine's sampler and the
    optimizer's scatter so both agree on where level l of material m lives.

    Zero-size Warp arrays carry a null pointer, so a layout without materials gets one dummy row.
    """

    def __init__(self, layout: MapLayout, device):
        self.mip = mip_layout(layout)
        m_count = len(layout.offsets)
        self.rows = max(m_count, 1)
        if self.mip.size >= 2**31:
            raise ValueError(f"map {layout.name!r}: {self.mip.size} floats exceed int32 offsets")

        def table(a, fill):
            out = np.full((self.rows, a.shape[1]), fill, np.int32)
            out[:m_count] = a
            return wp.array(out, dtype=wp.int32, device=device)

        levels = np.zeros(self.rows, np.int32)
        levels[:m_count] = self.mip.levels
        self.level_offset = table(self.mip.level_offset, -1)
        self.level_width = table(self.mip.level_width, 0)
        self.level_height = table(self.mip.level_height, 0)
        self.levels = wp.array(levels, dtype=wp.int32, device=device)
        self.channels = layout.channels
        self.max_levels = int(self.mip.levels.max()) if m_count else 0
        # Launch width of each level's kernels: the largest texel count any material has there.
        self.level_texels = [
            int((self.mip.level_width[:, lv].astype(np.int64) * self.mip.level_height[:, lv]).max())
            for lv in range(self.max_levels)
        ]


class TextureSetBuffer:
    """The mip chains of every material's map of one kind on `device`, in `mip_layout(layout)`.

    `upload(flat)` copies a flat map ([layout.size] float32, the MapLayout packing) into level 0
    and rebuilds the mips; `struct` is the `TextureSet` to pass to kernels (it holds references
    to this buffer's arrays). A layout where no material has the map still gives a valid struct
    with `levels` all 0, which the samplers treat as "no texture" (value 1.0).
    """

    def __init__(self, layout: MapLayout, device):
        self.layout = layout
        self.device = device
        tables = MipTables(layout, device)
        self.mip = tables.mip
        self.texels = wp.zeros(max(self.mip.size, 1), dtype=float, device=device)
        self.level_offset = tables.level_offset
        self.level_width = tables.level_width
        self.level_height = tables.level_height
        self.levels = tables.levels
        self.max_levels = tables.max_levels
        self._level_texels = tables.level_texels
        self._mip_launches = self._plan_mip_launches()  # the layout is fixed: planned once, not per render

        ts = TextureSet()
        ts.texels = self.texels
        ts.level_offset = self.level_offset
        ts.level_width = self.level_width
        ts.level_height = self.level_height
        ts.levels = self.levels
        ts.channels = layout.channels
        self.struct = ts

    def upload(self, flat) -> None:
        """Copy `flat` ([layout.size] float32 numpy, or wp.array(dtype=float) on any device) into
        level 0 and rebuild all mips."""
        size = self.layout.size
        if size == 0:
            return
        if isinstance(flat, wp.array):
            if flat.size != size:
                raise ValueError(f"map {self.layout.name!r}: expected {size} floats, got {flat.size}")
            src = flat
        else:
            a = np.ascontiguousarray(np.asarray(flat, np.float32).reshape(-1))
            if a.size != size:
                raise ValueError(f"map {self.layout.name!r}: expected {size} floats, got {a.size}")
            src = wp.array(a, dtype=float, device=self.device)
        wp.copy(self.texels, src, dest_offset=0, src_offset=0, count=size)
        self.build_mips()

    def _plan_mip_launches(self) -> list[tuple[int, int]]:
        launches, first = [], 1
        while first < self.max_levels:
            count = 1
            if self._level_texels[first - 1] <= MIP_GROUP_SOURCE_TEXELS:
                count = min(MIP_LEVELS_PER_LAUNCH, self.max_levels - first)
            launches.append((first, count))
            first += count
        return launches

    def mip_launches(self) -> list[tuple[int, int]]:
        """(first level, level count) of each build_mip_levels launch: one level a launch from a
        source level larger than MIP_GROUP_SOURCE_TEXELS, then up to MIP_LEVELS_PER_LAUNCH."""
        return list(self._mip_launches)

    def build_mips(self) -> None:
        """Rebuild levels 1.. from level 0, all materials at once, the small levels several a
        launch (build_mip_levels; the chain of one launch per level bit for bit)."""
        m_count = max(len(self.layout.offsets), 1)
        for first, count in self._mip_launches:
            wp.launch(
                build_mip_levels,
                dim=(m_count, count, self._level_texels[first]),
                inputs=[self.struct, first],
                device=self.device,
            )

    def numpy(self) -> np.ndarray:
        """The whole chain as numpy [mip.size] float32 (for tests and debugging)."""
        return self.texels.numpy()[: self.mip.size]
