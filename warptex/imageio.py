"""Image files in and out (PNG 8/16-bit, JPEG, EXR), sRGB transfer functions and atomic writes.

Every write goes to a temporary file in the destination folder and is renamed into place, so a
crash or a bad input never leaves a half-written file behind.
"""
from __future__ import annotations

import contextlib
import os
import re
import struct
import sys
import warnings
import zlib
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import WarptexError

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_JPEG_MAGIC = b"\xff\xd8"
# Target values beyond the largest half float are no radiance a renderer produces, and their squared
# errors overflow float32.
MAX_TARGET_VALUE = 65504.0


# ----------------------------------------------------------------------------- sRGB
# Both curves work in place on one float32 buffer (the same float32 operations in the same
# order as the textbook expression, so the same values): a paper-size report encodes several
# 36 x 1024^2 stacks, and the temporaries of the plain expression cost as much as the power.
def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """Exact piecewise sRGB EOTF (IEC 61966-2-1), elementwise; float32 in, float32 out."""
    x = np.asarray(x, np.float32)
    # the power branch only ever sees values above the knee, so it cannot produce NaN
    out = np.array(x)  # a copy, 0-d arrays included (in-place ufuncs need an array)
    np.maximum(out, np.float32(0.04045), out=out)
    out += np.float32(0.055)
    out /= np.float32(1.055)
    np.power(out, np.float32(2.4), out=out)
    np.putmask(out, x <= np.float32(0.04045), x / np.float32(12.92))
    return out


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """Exact piecewise inverse of `srgb_to_linear`, elementwise; float32 in, float32 out."""
    x = np.asarray(x, np.float32)
    out = np.array(x)
    np.maximum(out, np.float32(0.0031308), out=out)
    np.power(out, np.float32(1.0 / 2.4), out=out)
    out *= np.float32(1.055)
    out -= np.float32(0.055)
    np.putmask(out, x <= np.float32(0.0031308), x * np.float32(12.92))
    return out


# ----------------------------------------------------------------------------- atomic writes
def _temporary_name(name: str, attempt: int) -> str:
    """atomic_write's temporary for a file called `name`, beside it: `.NAME.PID.ATTEMPT.tmp`
    (the form remove_atomic_temporaries matches)."""
    return f".{name}.{os.getpid()}.{attempt}.tmp"


def remove_atomic_temporaries(folder: str | os.PathLike, names) -> None:
    """Remove the temporaries that atomic_write left in `folder` for the files called `names`
    when its process was killed mid-write (any pid: the caller must know no writer is live, e.g.
    under a lock). Regular files of exactly that form only; anything else stays."""
    pattern = re.compile(r"^\.(%s)\.\d+\.\d+\.tmp$" % "|".join(re.escape(n) for n in names))
    folder = Path(folder)
    if not folder.is_dir():
        return
    for entry in folder.iterdir():
        if pattern.match(entry.name) and entry.is_file() and not entry.is_symlink():
            try:
                entry.unlink()
            except OSError:
                pass


def atomic_write(path: str | os.PathLike, write: Callable[[str], None]) -> None:
    """Call `write(temporary_path)` and rename the result onto `path`; on any error remove it.

    The temporary file lives in the destination folder so that `os.replace` is an atomic rename
    (never a cross-device copy). Errors from the file system become a WarptexError naming `path`.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise WarptexError(f"cannot write: folder {folder} does not exist", path)
    tmp = None
    for attempt in range(100):
        candidate = folder / _temporary_name(path.name, attempt)
        try:
            # O_EXCL: never clobber a concurrent writer's temporary; 0o666 so the umask applies
            # exactly as for a normally created file
            fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        except OSError as e:
            raise WarptexError(f"cannot write: {e.strerror}", path) from e
        os.close(fd)
        tmp = candidate
        break
    if tmp is None:
        raise WarptexError("cannot write: no free temporary file name", path)
    try:
        write(str(tmp))
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise WarptexError(f"cannot write: {e.strerror or e}", path) from e
        raise


def _as_hwc(img: np.ndarray, path, allowed_channels=(1, 2, 3, 4)) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in allowed_channels or a.shape[0] == 0 or a.shape[1] == 0:
        raise WarptexError(
            f"image to write must be [H, W, C] with C in {allowed_channels}, got shape {a.shape}", path
        )
    a = a.astype(np.float32, copy=False)
    if not np.all(np.isfinite(a)):
        raise WarptexError("image to write contains NaN or infinite values", path)
    return a


# ----------------------------------------------------------------------------- PNG codec (16-bit)
def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _encode_png16(a: np.ndarray) -> bytes:
    """PNG bytes of a uint16 [H, W, C] array; Pillow cannot write 16-bit colour PNGs."""
    h, w, c = a.shape
    color_type = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    rows = a.astype(">u2").reshape(h, w * c).view(np.uint8)
    # filter "Up" on every row (the first row's prior row is zero): vectorized and compresses
    # smooth images far better than no filter
    filtered = rows.copy()
    filtered[1:] = rows[1:] - rows[:-1]
    scan = np.concatenate([np.full((h, 1), 2, np.uint8), filtered], axis=1)
    ihdr = struct.pack(">IIBBBBB", w, h, 16, color_type, 0, 0, 0)
    return (
        _PNG_MAGIC
        + _png_chunk(b"IHDR", ihdr)
        + _png_chunk(b"IDAT", zlib.compress(scan.tobytes(), 6))
        + _png_chunk(b"IEND", b"")
    )


def _png_header(data: bytes) -> tuple[int, int, int, int, int]:
    """(width, height, bit_depth, color_type, interlace) from a PNG's IHDR."""
    if len(data) < 33 or data[12:16] != b"IHDR":
        raise ValueError("missing IHDR")
    w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", data[16:29])
    return w, h, depth, ctype, interlace


def _unfilter_row_sequential(kind: int, row: list, prev: list, bpp: int) -> list:
    # Average and Paeth depend on the already-reconstructed left neighbour: inherently serial
    out = list(row)
    n = len(out)
    if kind == 3:
        for i in range(n):
            left = out[i - bpp] if i >= bpp else 0
            out[i] = (out[i] + ((left + prev[i]) >> 1)) & 255
    else:
        for i in range(n):
            if i >= bpp:
                a, c = out[i - bpp], prev[i - bpp]
            else:
                a = c = 0
            b = prev[i]
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if (pa <= pb and pa <= pc) else (b if pb <= pc else c)
            out[i] = (out[i] + pred) & 255
    return out


def _decode_png16(data: bytes, path) -> np.ndarray:
    """uint16 [H, W, C] from a non-interlaced 16-bit grey+alpha / RGB / RGBA PNG."""
    w, h, depth, ctype, interlace = _png_header(data)
    channels = {0: 1, 4: 2, 2: 3, 6: 4}[ctype]
    if interlace:
        raise WarptexError("interlaced 16-bit colour PNGs are not supported; re-save without interlacing", path)
    pos, idat = 8, []
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        if kind == b"IDAT":
            idat.append(data[pos + 8 : pos + 8 + length])
        elif kind == b"IEND":
            break
        pos += 12 + length
    raw = zlib.decompress(b"".join(idat))
    bpp = channels * 2
    stride = w * bpp
    if len(raw) < h * (stride + 1):
        raise ValueError("truncated image data")
    scan = np.frombuffer(raw, np.uint8, count=h * (stride + 1)).reshape(h, stride + 1)
    kinds = scan[:, 0]
    out = np.empty((h, stride), np.uint8)
    prev = np.zeros(stride, np.uint8)
    for y in range(h):
        row = scan[y, 1:]
        kind = int(kinds[y])
        if kind == 0:
            rec = row
        elif kind == 1:
            # Sub is a running sum per byte lane; uint8 accumulation wraps mod 256 as PNG wants
            rec = np.cumsum(row.reshape(w, bpp), axis=0, dtype=np.uint8).reshape(-1)
        elif kind == 2:
            rec = row + prev
        elif kind in (3, 4):
            rec = np.array(_unfilter_row_sequential(kind, row.tolist(), prev.tolist(), bpp), np.uint8)
        else:
            raise ValueError(f"bad filter type {kind}")
        out[y] = rec
        prev = out[y]
    return out.view(">u2").reshape(h, w, channels).astype(np.uint16)


# ----------------------------------------------------------------------------- reading
def _check_readable(path) -> bytes:
    p = Path(path)
    if not p.exists():
        raise WarptexError("file not found", path)
    if p.is_dir():
        raise WarptexError("is a folder, not an image file", path)
    try:
        return p.read_bytes()
    except OSError as e:
        raise WarptexError(f"cannot read: {e.strerror}", path) from e


def _pil_to_array(im) -> np.ndarray:
    """float32 [H, W, C] as stored (0..1) from a Pillow image of any common mode."""
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N"):
        return (np.asarray(im, np.uint16).astype(np.float32) / 65535.0)[:, :, None]
    if mode == "I":
        # Pillow opens 16-bit grey PNGs as 32-bit int mode "I" holding 0..65535
        return (np.asarray(im, np.float64) / 65535.0).astype(np.float32)[:, :, None]
    if mode == "F":
        return np.asarray(im, np.float32)[:, :, None]
    if mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
    elif mode in ("1", "CMYK", "YCbCr", "LAB", "HSV"):
        im = im.convert("L" if mode == "1" else "RGB")
    elif mode == "PA":
        im = im.convert("RGBA")
    a = np.asarray(im)
    if a.ndim == 2:
        a = a[:, :, None]
    return a.astype(np.float32) / 255.0


@contextlib.contextmanager
def _native_stderr_silenced():
    """OpenEXR's C library prints its own lines about a corrupt file straight to file descriptor 2;
    the exception it then raises becomes warptex's one error line, so those lines are dropped."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _exr_size(path) -> tuple[int, int]:
    """(width, height) of an EXR from its header, without reading the pixels."""
    import OpenEXR

    try:
        with _native_stderr_silenced():
            lo, hi = OpenEXR.File(str(path), header_only=True).header()["dataWindow"]
    except Exception as e:
        raise WarptexError(f"not a readable EXR file ({e})", path) from e
    return int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)


def _read_exr(path) -> np.ndarray:
    import OpenEXR

    from .limits import check_image_pixels

    check_image_pixels(*_exr_size(path), "the image", path)
    try:
        with _native_stderr_silenced(), OpenEXR.File(str(path)) as f:
            channels = {k: np.asarray(v.pixels) for k, v in f.channels().items()}
    except Exception as e:  # OpenEXR raises RuntimeError with its own message
        raise WarptexError(f"not a readable EXR file ({e})", path) from e
    for key in ("RGBA", "RGB"):
        if key in channels:
            return channels[key].astype(np.float32)
    if len(channels) == 1:
        a = next(iter(channels.values())).astype(np.float32)
        return a[:, :, None] if a.ndim == 2 else a
    for key in ("Y", "L", "R"):
        if key in channels:
            return channels[key].astype(np.float32)[:, :, None]
    raise WarptexError(f"EXR has no RGB, RGBA or single channel (channels: {sorted(channels)})", path)


def _decoder_problem(e: Exception) -> str:
    """A decoder's exception as words: Pillow's 'cannot identify image file <_io.BytesIO ...>'
    names an object, not the problem."""
    from PIL import UnidentifiedImageError

    if isinstance(e, UnidentifiedImageError):
        return "not a PNG, JPEG or other image format Pillow reads"
    return f"{type(e).__name__}: {e}"


def read_image(path: str | os.PathLike, reduce_to: tuple[int, int] | None = None) -> np.ndarray:
    """Image file -> float32 [H, W, C] (C in 1..4), values as stored, no colour decoding.

    PNG (8 or 16 bit) and JPEG become 0..1; EXR keeps its float values (half becomes float32).
    Images of more than limits.MAX_IMAGE_PIXELS are refused from their header, before decoding.
    reduce_to (width, height): an 8-bit image at least twice that size in both directions is
    box-reduced by a whole factor while still 8-bit, so a huge target for a small camera never
    exists as floats (the caller resizes the rest of the way).
    Raises WarptexError naming the file when it is missing or not a readable image.
    """
    data = _check_readable(path)
    return decode_image(data, path, reduce_to)


def decode_image(data: bytes, path, reduce_to: tuple[int, int] | None = None, what: str = "the image") -> np.ndarray:
    """`read_image` of the bytes `data` of the file (or embedded image) `path`."""
    from .limits import check_image_pixels

    if not data:
        raise WarptexError("is empty (0 bytes), not an image", path)
    if data[:4] == _EXR_MAGIC:
        return _read_exr(path)
    try:
        if data[:8] == _PNG_MAGIC:
            w, h, depth, ctype, _ = _png_header(data)
            check_image_pixels(w, h, what, path)
            if depth == 16 and ctype in (2, 4, 6):
                return _decode_png16(data, path).astype(np.float32) / 65535.0
        import io

        from PIL import Image

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(io.BytesIO(data))
        with im:
            check_image_pixels(im.width, im.height, what, path)
            if reduce_to is not None:
                factor = min(im.width // max(reduce_to[0], 1), im.height // max(reduce_to[1], 1))
                if factor >= 2 and im.mode in ("L", "LA", "RGB", "RGBA", "P"):
                    im = (im.convert("RGBA") if im.mode == "P" else im).reduce(factor)
            im.load()
            a = _pil_to_array(im)
    except WarptexError:
        raise
    except Exception as e:
        raise WarptexError(f"not a readable image file ({_decoder_problem(e)})", path) from e
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise WarptexError("image is empty", path)
    return a


def verify_image(data: bytes, path, what: str = "texture") -> tuple[int, int]:
    """Decode `data` (the bytes of `path`, a file or an embedded image) as an image would be
    used, without keeping it: a 0-byte, non-image, truncated or oversized one is a WarptexError
    naming it. Returns (width, height)."""
    from .limits import check_texture_size

    if not data:
        raise WarptexError(f"{what} image is empty (0 bytes)", path)
    if data[:4] == _EXR_MAGIC:
        raise WarptexError(f"{what} image is an EXR; glTF and OBJ textures are PNG or JPEG", path)
    try:
        import io

        from PIL import Image

        if data[:8] == _PNG_MAGIC:
            w, h, *_ = _png_header(data)
            check_texture_size(w, h, f"the {what} image", path)
        with warnings.catch_warnings():
            # Pillow's own bomb warning fires below our limit's error: ours is the one message
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(io.BytesIO(data))
        with im:
            check_texture_size(im.width, im.height, f"the {what} image", path)
            im.load()
            return im.width, im.height
    except WarptexError:
        raise
    except Exception as e:
        raise WarptexError(f"not a readable {what} image ({_decoder_problem(e)})", path) from e


def read_target(path: str | os.PathLike, reduce_to: tuple[int, int] | None = None
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """Target image -> (rgb float32 [H, W, 3] linear, alpha float32 [H, W] or None).

    PNG/JPEG are decoded from sRGB; EXR is taken as already linear. Grey images are expanded to
    three channels. Raises WarptexError for NaN/infinite EXR values and for EXR values beyond
    MAX_TARGET_VALUE, whose squared errors overflow float32 (the loss would be inf at every step).
    reduce_to: see `read_image`.
    """
    img = read_image(path, reduce_to)
    with open(path, "rb") as f:
        is_exr = f.read(4) == _EXR_MAGIC
    c = img.shape[2]
    color = img[:, :, :1] if c in (1, 2) else img[:, :, :3]
    alpha = img[:, :, c - 1] if c in (2, 4) else None
    if not np.all(np.isfinite(img)):
        raise WarptexError("target image contains NaN or infinite values", path)
    largest = float(np.abs(img).max())
    if largest > MAX_TARGET_VALUE:
        raise WarptexError(f"target image has values up to {largest:.3g}; the limit is {MAX_TARGET_VALUE:g} "
                           "(the largest half float: larger ones overflow the loss)", path)
    if c in (1, 2):
        color = np.repeat(color, 3, axis=2)
    rgb = color.astype(np.float32) if is_exr else srgb_to_linear(color)
    return np.ascontiguousarray(rgb), None if alpha is None else np.ascontiguousarray(alpha, np.float32)


# ----------------------------------------------------------------------------- writing
def encode_png(img: np.ndarray, bits: int = 8, srgb: bool = True, path=None) -> bytes:
    """PNG bytes of a linear float image [H, W, C], C in 1..4 (alpha is never sRGB-encoded).

    Values are clipped to 0..1 after encoding. `path` only names the file in error messages.
    """
    if bits not in (8, 16):
        raise WarptexError(f"PNG bit depth must be 8 or 16, got {bits}", path)
    a = _as_hwc(img, path)
    c = a.shape[2]
    color_channels = c if c in (1, 3) else c - 1
    out = a.copy()
    if srgb:
        out[:, :, :color_channels] = linear_to_srgb(out[:, :, :color_channels])
    scale = 255.0 if bits == 8 else 65535.0
    q = np.rint(np.clip(out, 0.0, 1.0) * scale)
    if bits == 16:
        return _encode_png16(q.astype(np.uint16))
    import io

    from PIL import Image

    q8 = q.astype(np.uint8)
    # Pillow infers L / LA / RGB / RGBA from the array's shape
    im = Image.fromarray(q8[:, :, 0] if c == 1 else q8)
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()


def write_png(path: str | os.PathLike, img: np.ndarray, bits: int = 8, srgb: bool = True) -> None:
    """Write a linear float image [H, W, C] (C in 1, 2, 3, 4) as an 8- or 16-bit PNG, atomically.

    With `srgb=True` colour channels are sRGB-encoded; alpha (C = 2 or 4) is always stored as is.
    """
    data = encode_png(img, bits, srgb, path)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(data)

    atomic_write(path, write)


def write_exr(path: str | os.PathLike, img: np.ndarray) -> None:
    """Write a float image [H, W, C] (C in 1, 3, 4; linear) as a float32 ZIP-compressed EXR, atomically."""
    import OpenEXR

    a = np.ascontiguousarray(_as_hwc(img, path, (1, 3, 4)))
    name = {1: "Y", 3: "RGB", 4: "RGBA"}[a.shape[2]]
    pixels = a[:, :, 0].copy() if a.shape[2] == 1 else a
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}

    def write(tmp: str) -> None:
        with OpenEXR.File(header, {name: pixels}) as f:
            f.write(tmp)

    atomic_write(path, write)


def write_image(path: str | os.PathLike, img: np.ndarray, bits: int = 8) -> None:
    """Write by extension: `.exr` as linear float32 EXR, anything else as an sRGB PNG."""
    if Path(path).suffix.lower() == ".exr":
        write_exr(path, img)
    else:
        write_png(path, img, bits=bits)
