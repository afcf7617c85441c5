"""The Warp engine's image-based lighting tables (`warptex.lights.Environment.tables`: SH9
irradiance, the GGX-prefiltered radiance levels, the split-sum table) as GL uniforms and float
textures, read by shade.frag with the lookups of kernels/environment.py."""
from __future__ import annotations

import numpy as np

from ...errors import WarptexError

MAX_LEVELS = 8  # the size of shade.frag's env_level array
RADIANCE_UNIT = 6  # texture units after the six material maps (0..5)
BRDF_UNIT = 7


class GLEnvironment:
    """The tables of one `warptex.lights.Environment` (or none) on the GL context.

    The prefiltered levels are stacked into one RGB32F atlas, level l in rows
    env_level[l].x .. + height, columns 0 .. width; the shader fetches texels (texelFetch) and
    blends them itself, with the Warp kernels' wrap / clamp rules and weights, instead of leaving
    the filtering to the driver, so both engines read the same numbers.
    """

    def __init__(self, ctx, environment):
        self.levels = 0
        self._textures = []
        if environment is None:
            return
        t = environment.tables()
        levels = [np.asarray(lv, np.float32) for lv in t["levels"]]
        if len(levels) > MAX_LEVELS:
            raise WarptexError(f"the OpenGL engine takes at most {MAX_LEVELS} prefiltered levels, got {len(levels)}")
        width = max(lv.shape[1] for lv in levels)
        rows = np.cumsum([0] + [lv.shape[0] for lv in levels])
        atlas = np.zeros((int(rows[-1]), width, 3), np.float32)
        self.level_table = np.zeros((MAX_LEVELS, 3), np.int32)  # (first row, width, height)
        for i, lv in enumerate(levels):
            atlas[rows[i]:rows[i + 1], :lv.shape[1]] = lv
            self.level_table[i] = (rows[i], lv.shape[1], lv.shape[0])
        brdf = np.ascontiguousarray(t["brdf"], np.float32)  # [S, S, 2]: row = roughness, column = n.v
        self.radiance = self._texture(ctx, atlas)
        self.brdf = self._texture(ctx, brdf)
        self.brdf_size = int(brdf.shape[0])
        self.sh = np.asarray(t["sh"], np.float32).reshape(9, 3)
        self.levels = len(levels)

    def _texture(self, ctx, image: np.ndarray):
        h, w, c = image.shape
        tex = ctx.texture((w, h), c, np.ascontiguousarray(image).tobytes(), dtype="f4")
        tex.filter = (ctx.NEAREST, ctx.NEAREST)  # texelFetch only; no driver filtering
        self._textures.append(tex)
        return tex

    def set_uniforms(self, program, set_uniform, write) -> None:
        """Write the tables into `program`'s env_* uniforms (levels 0: no environment)."""
        set_uniform(program, "env_levels", self.levels)
        if self.levels == 0:
            return
        write(program, "env_sh", self.sh)
        if "env_level" in program:
            program["env_level"].write(self.level_table.tobytes())
        set_uniform(program, "env_brdf_size", self.brdf_size)
        set_uniform(program, "env_radiance", RADIANCE_UNIT)
        set_uniform(program, "env_brdf", BRDF_UNIT)

    def bind(self) -> None:
        if self.levels:
            self.radiance.use(location=RADIANCE_UNIT)
            self.brdf.use(location=BRDF_UNIT)
