"""Image I/O: round trips, sRGB transfer, the 16-bit PNG codec, targets, errors, atomic writes."""
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from warptex.errors import WarptexError
from warptex.imageio import (
    linear_to_srgb,
    read_image,
    read_target,
    srgb_to_linear,
    write_exr,
    write_png,
)


def test_srgb_known_values_and_inverse():
    assert srgb_to_linear(np.float32(0.5)) == pytest.approx(0.214041, abs=1e-6)
    assert srgb_to_linear(np.float32(0.04)) == pytest.approx(0.04 / 12.92, rel=1e-6)
    assert linear_to_srgb(np.float32(1.0)) == pytest.approx(1.0, abs=1e-6)
    x = np.linspace(0, 1, 4001, dtype=np.float32)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(x)), x, atol=2e-6)
    assert srgb_to_linear(x).dtype == np.float32
    assert np.all(np.isfinite(linear_to_srgb(np.array([-1.0, 2.0], np.float32))))


def test_srgb_curves_are_the_textbook_expressions_bit_for_bit():
    # The curves run in place on one buffer for speed; they must stay the formulas' float32 values.
    x = np.concatenate([np.linspace(-0.1, 1.2, 20001, dtype=np.float32),
                        np.array([0.0031308, 0.04045, np.nan, np.inf, -np.inf, -0.0], np.float32)])
    encode = np.where(x <= 0.0031308, x * 12.92, 1.055 * np.maximum(x, 0.0031308) ** (1.0 / 2.4) - 0.055)
    decode = np.where(x <= 0.04045, x / 12.92, ((np.maximum(x, 0.04045) + 0.055) / 1.055) ** 2.4)
    assert np.array_equal(linear_to_srgb(x), encode.astype(np.float32), equal_nan=True)
    assert np.array_equal(srgb_to_linear(x), decode.astype(np.float32), equal_nan=True)
    grid = x[:20001].reshape(3, 59, 113)  # shapes kept; the input is not written to
    before = grid.copy()
    assert linear_to_srgb(grid).shape == grid.shape and np.array_equal(grid, before)
    assert np.ndim(linear_to_srgb(0.5)) == 0 and np.ndim(srgb_to_linear(np.float32(0.5))) == 0


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("bits", [8, 16])
def test_png_round_trip(tmp_path, rng, channels, bits):
    img = rng.random((13, 17, channels)).astype(np.float32)
    path = tmp_path / "a.png"
    write_png(path, img, bits=bits)
    back = read_image(path)
    assert back.shape == img.shape and back.dtype == np.float32
    color = channels if channels in (1, 3) else channels - 1
    step = 1.0 / (255 if bits == 8 else 65535)
    # colour is stored sRGB-encoded: compare in the encoded domain, within half a code value
    np.testing.assert_allclose(back[..., :color], linear_to_srgb(img[..., :color]), atol=0.5 * step + 1e-6)
    if color < channels:  # alpha is stored linearly
        np.testing.assert_allclose(back[..., color:], img[..., color:], atol=0.5 * step + 1e-6)


def test_png_alpha_not_encoded_and_raw_write(tmp_path):
    img = np.full((2, 2, 4), 0.5, np.float32)
    write_png(tmp_path / "a.png", img)
    raw = np.asarray(Image.open(tmp_path / "a.png"))
    assert raw[0, 0, 3] == 128 and raw[0, 0, 0] == round(255 * float(linear_to_srgb(np.float32(0.5))))
    write_png(tmp_path / "b.png", img, srgb=False)
    assert np.asarray(Image.open(tmp_path / "b.png"))[0, 0, 0] == 128


def _png16_with_filters(a: np.ndarray) -> bytes:
    """A 16-bit PNG whose rows cycle through all five filter types (reference encoder)."""
    h, w, c = a.shape
    rows = a.astype(">u2").reshape(h, w * c).view(np.uint8).astype(int)
    bpp = 2 * c
    out = []
    prev = np.zeros(rows.shape[1], int)
    for y in range(h):
        kind, row = y % 5, rows[y]
        left = np.concatenate([np.zeros(bpp, int), row[:-bpp]])
        upleft = np.concatenate([np.zeros(bpp, int), prev[:-bpp]])
        if kind == 0:
            f = row
        elif kind == 1:
            f = row - left
        elif kind == 2:
            f = row - prev
        elif kind == 3:
            f = row - (left + prev) // 2
        else:
            p = left + prev - upleft
            pa, pb, pc = abs(p - left), abs(p - prev), abs(p - upleft)
            pred = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, prev, upleft))
            f = row - pred
        out.append(bytes([kind]) + (f % 256).astype(np.uint8).tobytes())
        prev = row

    def chunk(k, d):
        return struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d))

    ctype = {2: 4, 3: 2, 4: 6}[c]
    ihdr = struct.pack(">IIBBBBB", w, h, 16, ctype, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"".join(out))) + chunk(b"IEND", b"")


@pytest.mark.parametrize("channels", [2, 3, 4])
def test_png16_decoder_all_filters(tmp_path, rng, channels):
    a = rng.integers(0, 65536, (11, 9, channels)).astype(np.uint16)
    (tmp_path / "f.png").write_bytes(_png16_with_filters(a))
    np.testing.assert_array_equal(np.rint(read_image(tmp_path / "f.png") * 65535).astype(np.uint16), a)


def test_grey16_png_and_jpeg(tmp_path):
    a = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 5000).astype(np.uint16)
    Image.fromarray(a).save(tmp_path / "g.png")
    np.testing.assert_allclose(read_image(tmp_path / "g.png")[..., 0], a / 65535.0, atol=1e-7)
    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(tmp_path / "c.jpg", quality=95)
    jpg = read_image(tmp_path / "c.jpg")
    assert jpg.shape == (8, 8, 3) and abs(float(jpg.mean()) - 200 / 255) < 0.02


@pytest.mark.parametrize("channels", [1, 3, 4])
def test_exr_round_trip_exact(tmp_path, rng, channels):
    img = (rng.random((7, 5, channels)) * 10 - 2).astype(np.float32)
    write_exr(tmp_path / "a.exr", img)
    back = read_image(tmp_path / "a.exr")
    np.testing.assert_array_equal(back, img)


def test_read_target_decodes_srgb_and_keeps_exr_linear(tmp_path):
    img = np.zeros((4, 4, 4), np.float32)
    img[..., :3] = 0.25
    img[..., 3] = np.linspace(0, 1, 4)[None, :]
    write_png(tmp_path / "t.png", img, bits=16)
    rgb, alpha = read_target(tmp_path / "t.png")
    np.testing.assert_allclose(rgb, 0.25, atol=1e-4)
    np.testing.assert_allclose(alpha, img[..., 3], atol=1e-4)
    write_exr(tmp_path / "t.exr", img[..., :3] * 3)
    rgb, alpha = read_target(tmp_path / "t.exr")
    np.testing.assert_allclose(rgb, 0.75, atol=1e-6)
    assert alpha is None and rgb.shape == (4, 4, 3)
    Image.fromarray(np.full((3, 3), 255, np.uint8)).save(tmp_path / "grey.png")
    rgb, alpha = read_target(tmp_path / "grey.png")
    assert rgb.shape == (3, 3, 3) and alpha is None and np.allclose(rgb, 1.0)


def test_read_errors_name_the_file(tmp_path):
    with pytest.raises(WarptexError, match="not found") as e:
        read_image(tmp_path / "missing.png")
    assert "missing.png" in str(e.value)
    (tmp_path / "junk.png").write_bytes(b"this is not an image at all")
    with pytest.raises(WarptexError, match="junk.png"):
        read_image(tmp_path / "junk.png")
    (tmp_path / "junk.exr").write_bytes(b"\x76\x2f\x31\x01garbage")
    with pytest.raises(WarptexError, match="junk.exr"):
        read_image(tmp_path / "junk.exr")
    nan = np.full((2, 2, 3), np.nan, np.float32)
    write_exr_path = tmp_path / "nan.exr"
    with pytest.raises(WarptexError, match="NaN"):
        write_exr(write_exr_path, nan)


def test_write_errors_and_atomicity(tmp_path):
    good = np.full((4, 4, 3), 0.5, np.float32)
    target = tmp_path / "out.png"
    write_png(target, good)
    before = target.read_bytes()
    bad = good.copy()
    bad[1, 1, 1] = np.nan
    with pytest.raises(WarptexError, match="out.png"):
        write_png(target, bad)
    with pytest.raises(WarptexError):
        write_png(target, np.zeros((4, 4, 5), np.float32))
    with pytest.raises(WarptexError):
        write_png(target, good, bits=12)
    # failed writes leave the old file untouched and no temporary behind
    assert target.read_bytes() == before
    write_exr(tmp_path / "out.exr", good)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr", "out.png"]
    with pytest.raises(WarptexError, match="does not exist"):
        write_png(tmp_path / "no" / "such" / "dir.png", good)


def test_atomic_write_cleans_up_on_exception(tmp_path):
    from warptex.imageio import atomic_write

    def boom(tmp):
        with open(tmp, "wb") as f:
            f.write(b"half")
        raise RuntimeError("crash mid-write")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "x.bin", boom)
    assert list(tmp_path.iterdir()) == []
