"""The documented ceilings on work and memory, checked before anything is allocated.

Each check raises a WarptexError that names the file (or option) and gives the number, so a
request that cannot fit is refused in a second instead of growing until the machine gives out.
"""
from __future__ import annotations

from .errors import WarptexError

# Rendered pixels of one job: views x width x height x supersample^2. The paper's workload is
# 36 x 1024^2 (38M); 36 x 2048^2 (151M) took 26 GiB on one H100, so 2^28 (268M) is about what
# one 80 GB card holds. Every per-pixel buffer of the engine and the optimizer scales with it.
MAX_VIEW_PIXELS = 1 << 28
# One image side (after supersampling): Warp's launch and array dimensions are 32-bit, and the
# rasterizer's 8-bit sub-pixel fixed point is exact to well beyond this.
MAX_IMAGE_SIDE = 16384
# Any image file read (target, mask, texture), from its header before decoding: 8192^2. Protects
# against decompression bombs (a few kB of PNG that inflate to gigabytes).
MAX_IMAGE_PIXELS = 8192 * 8192
# Texture maps: a side above MAX_TEXTURE_SIDE is refused; one above scene.MAX_TEXTURE_SIZE (4096)
# is optimized downscaled.
MAX_TEXTURE_SIDE = 8192


def check_image_size(width: int, height: int, what: str, path=None, supersample: int = 1) -> None:
    """Refuse an image side beyond MAX_IMAGE_SIDE (after supersampling)."""
    side = max(int(width), int(height)) * int(supersample)
    if side > MAX_IMAGE_SIDE:
        extra = f" x supersample {supersample}" if supersample > 1 else ""
        raise WarptexError(f"{what} {width}x{height}{extra} has a side of {side} pixels; the limit is "
                           f"{MAX_IMAGE_SIDE}", path)


def check_view_pixels(views: int, width: int, height: int, supersample: int = 1, path=None) -> None:
    """Refuse views x width x height x supersample^2 beyond MAX_VIEW_PIXELS (and any side beyond
    MAX_IMAGE_SIDE) before a single buffer of that size exists."""
    check_image_size(width, height, "the image size", path, supersample)
    total = int(views) * int(width) * int(height) * int(supersample) ** 2
    if total > MAX_VIEW_PIXELS:
        extra = f" x {supersample}^2 supersampling" if supersample > 1 else ""
        raise WarptexError(f"{views} views of {width}x{height}{extra} are {total:,} pixels; the limit is "
                           f"{MAX_VIEW_PIXELS:,} (views x pixels)", path)


def check_image_pixels(width: int, height: int, what: str, path=None) -> None:
    """Refuse an image file of more than MAX_IMAGE_PIXELS, from its header (decompression bombs)."""
    if int(width) * int(height) > MAX_IMAGE_PIXELS:
        raise WarptexError(f"{what} is {width}x{height} = {int(width) * int(height):,} pixels; the limit is "
                           f"{MAX_IMAGE_PIXELS:,} (8192^2)", path)


def check_texture_size(width: int, height: int, what: str, path=None) -> None:
    """Refuse a texture map with a side beyond MAX_TEXTURE_SIDE."""
    check_image_pixels(width, height, what, path)
    if max(int(width), int(height)) > MAX_TEXTURE_SIDE:
        raise WarptexError(f"{what} is {width}x{height}; the texture size limit is {MAX_TEXTURE_SIDE}", path)
