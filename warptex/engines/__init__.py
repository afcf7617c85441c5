"""Engines the optimizer can drive, and the protocol they share (written down here, once).

An engine is any object with these three members; the optimizer, the back-projection and the
tools reach an engine through nothing else (docs/engines.md is the guide to writing one):

    textures: warptex.Textures
        The asset's own maps: name -> flat float32 [layout.size] in `textures.layouts[name]`
        (all materials packed, texel (x, y) channel c of material m at
        offsets[m] + (y * width + x) * C + c; linear values, glTF uv, row 0 at v = 0).

    render(cameras, textures) -> [V,H,W,4] float32 (numpy, or a wp.array of vec4, flat or [V,H,W])
        Every view of `cameras` (warptex.Cameras, OpenGL camera axes, pixel centres at
        (x + 0.5, y + 0.5), row 0 at the top): LINEAR rgb premultiplied by coverage, coverage in
        the 4th channel. `textures` maps names to flat maps in the layouts above (numpy or
        wp.array); maps it does not name are the asset's own.

    uv_map(cameras) -> UVMap (warptex.engine.UVMap), flat [V*H*W] arrays on the optimizer's device:
        material (int32, -1 = background or a part without uvs), uv (vec2, glTF), uv_dx, uv_dy
        (vec2, d uv / d pixel x and y), coverage (float32 in [0, 1]) and
        lod: {map name: float32 [V*H*W]}, the level of detail the engine's sampler used for that
        map at each pixel (0 where the material has no such map). The scatter transposes the
        sampling at exactly these levels; an engine that leaves `lod` empty gets the isotropic
        trilinear formula from uv_dx, uv_dy.

Implementations: `warptex.engines.warp.WarpEngine` (the Warp rasterizer, `warptex.Renderer`)
and `warptex.engines.opengl.OpenGLEngine` (GLSL through headless EGL, moderngl).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from ..engine import UVMap

ENGINE_NAMES = ("warp", "opengl")

__all__ = ["ENGINE_NAMES", "Engine", "UVMap", "make_engine"]


@runtime_checkable
class Engine(Protocol):
    """What the optimizer needs of an engine (the module docstring has the exact contract)."""

    textures: object

    def render(self, cameras, textures=None): ...

    def uv_map(self, cameras) -> UVMap: ...


def make_engine(name: str, scene, **options):
    """An engine by name ("warp" or "opengl") for `scene`; options are the engine's keywords
    (shader, lights, supersample, device, exposure, tonemap, ldr, ...)."""
    from ..errors import WarptexError

    if name == "warp":
        from .warp import WarpEngine

        return WarpEngine(scene, **options)
    if name == "opengl":
        from .opengl import OpenGLEngine

        return OpenGLEngine(scene, **options)
    raise WarptexError(f"unknown engine {name!r}; engines: {', '.join(ENGINE_NAMES)}")
