"""The Warp engine as one implementation of the engine protocol (warptex.engines): the tile
rasterizer and Warp shading kernels of `warptex.engine.Renderer`, which stays where it is.
It reports its sampler's own level of detail in `UVMap.lod` (kernels/sampling.sampler_lod)."""
from ..engine import Renderer, UVMap

WarpEngine = Renderer

__all__ = ["WarpEngine", "UVMap"]
