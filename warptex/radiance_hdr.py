"""Radiance RGBE (.hdr) images, the usual format of equirectangular environment maps: a reader
(flat and run-length encoded scanlines) and a writer (run-length encoded, for tests and tools).

No installed dependency reads .hdr without a downloaded binary plugin, and the format is small.
"""
from __future__ import annotations

import os

import numpy as np

from .errors import WarptexError

_MAGICS = (b"#?RADIANCE", b"#?RGBE")


def _decode_rle_scanline(data: memoryview, pos: int, width: int, path) -> tuple[np.ndarray, int]:
    """One new-style RLE scanline (after its 4-byte marker): 4 planes of runs / literal spans."""
    out = np.empty((4, width), np.uint8)
    for c in range(4):
        x = 0
        while x < width:
            if pos >= len(data):
                raise WarptexError("truncated .hdr file (scanline data ends early)", path)
            count = data[pos]
            pos += 1
            if count > 128:  # a run of one byte
                count -= 128
                if count > width - x or pos >= len(data):
                    raise WarptexError("corrupt .hdr scanline (run longer than the row)", path)
                out[c, x : x + count] = data[pos]
                pos += 1
            else:
                if count == 0 or count > width - x or pos + count > len(data):
                    raise WarptexError("corrupt .hdr scanline (bad literal span)", path)
                out[c, x : x + count] = np.frombuffer(data[pos : pos + count], np.uint8)
                pos += count
            x += count
    return out.T, pos


def read_hdr(path: str | os.PathLike) -> np.ndarray:
    """Read a Radiance .hdr file -> float32 [H, W, 3] linear radiance (rows top to bottom).

    Raises WarptexError naming the file for anything it cannot read (only the standard
    "-Y H +X W" orientation and 32-bit_rle_rgbe format are accepted).
    """
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as exc:
        raise WarptexError(f"cannot read ({exc.strerror or exc})", path) from None
    if not raw.startswith(_MAGICS):
        raise WarptexError("not a Radiance .hdr file (no #?RADIANCE header)", path)
    end = raw.find(b"\n\n")
    if end < 0:
        raise WarptexError("truncated .hdr header", path)
    header = raw[:end].decode("latin-1").splitlines()
    fmt = [line for line in header if line.startswith("FORMAT=")]
    if fmt and fmt[0].strip() != "FORMAT=32-bit_rle_rgbe":
        raise WarptexError(f"unsupported .hdr pixel format {fmt[0][7:]!r} (only 32-bit_rle_rgbe)", path)
    nl = raw.find(b"\n", end + 2)
    if nl < 0:
        raise WarptexError("truncated .hdr file (no resolution line)", path)
    parts = raw[end + 2 : nl].decode("latin-1").split()
    if len(parts) != 4 or parts[0] != "-Y" or parts[2] != "+X" or not (parts[1].isdigit() and parts[3].isdigit()):
        raise WarptexError(f"unsupported .hdr resolution line {' '.join(parts)!r} (expected '-Y H +X W')", path)
    height, width = int(parts[1]), int(parts[3])
    if height < 1 or width < 1:
        raise WarptexError("empty .hdr image", path)
    data = memoryview(raw)
    pos = nl + 1
    rgbe = np.empty((height, width, 4), np.uint8)
    for y in range(height):
        if 8 <= width < 32768 and pos + 4 <= len(data) and data[pos] == 2 and data[pos + 1] == 2 and data[pos + 2] < 128:
            if (data[pos + 2] << 8 | data[pos + 3]) != width:
                raise WarptexError("corrupt .hdr scanline (width mismatch)", path)
            rgbe[y], pos = _decode_rle_scanline(data, pos + 4, width, path)
        else:  # flat scanline
            if pos + 4 * width > len(data):
                raise WarptexError("truncated .hdr file (pixel data ends early)", path)
            rgbe[y] = np.frombuffer(data[pos : pos + 4 * width], np.uint8).reshape(width, 4)
            pos += 4 * width
    exponent = rgbe[:, :, 3].astype(np.int32)
    scale = np.where(exponent > 0, np.ldexp(1.0, exponent - 136), 0.0).astype(np.float32)
    return rgbe[:, :, :3].astype(np.float32) * scale[:, :, None]


def encode_hdr(img: np.ndarray) -> bytes:
    """float [H, W, 3] (>= 0) -> .hdr bytes, RLE scanlines (literal spans) where the width allows."""
    img = np.maximum(np.asarray(img, np.float64), 0.0)
    height, width = img.shape[:2]
    peak = img.max(axis=2)
    mantissa, exponent = np.frexp(peak)
    keep = peak > 1e-32
    scale = np.where(keep, mantissa * 256.0 / np.where(keep, peak, 1.0), 0.0)
    rgbe = np.zeros((height, width, 4), np.uint8)
    rgbe[:, :, :3] = np.clip(np.floor(img * scale[:, :, None]), 0, 255).astype(np.uint8)
    rgbe[:, :, 3] = np.where(keep, exponent + 128, 0).astype(np.uint8)
    out = [b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", f"-Y {height} +X {width}\n".encode()]
    for y in range(height):
        if 8 <= width < 32768:
            out.append(bytes([2, 2, width >> 8, width & 255]))
            for c in range(4):
                plane = rgbe[y, :, c].tobytes()
                for x in range(0, width, 128):
                    span = plane[x : x + 128]
                    out.append(bytes([len(span)]) + span)
        else:
            out.append(rgbe[y].tobytes())
    return b"".join(out)
