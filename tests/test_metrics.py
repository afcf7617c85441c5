"""Image metrics against values known in closed form."""
import numpy as np
import pytest

from warptex.errors import WarptexError
from warptex.metrics import (evaluate_views, flip, linear_to_srgb, psnr, ssim, texture_psnr)


def _image(shape=(2, 32, 40, 3), seed=0):
    return np.random.default_rng(seed).uniform(0.1, 0.8, shape).astype(np.float32)


def test_psnr_constant_offset_is_20db():
    a = _image()
    assert psnr(a, a + 0.1, space="linear") == pytest.approx(20.0, abs=1e-5)
    assert psnr(a[0], a[0] + 0.1, space="linear") == pytest.approx(20.0, abs=1e-5)
    expected = 20.0 + 20 * np.log10(2)
    assert psnr(a, a + 0.1, space="linear", data_range=2.0) == pytest.approx(expected, abs=1e-5)
    assert psnr(a, a) == np.inf


def test_psnr_is_mean_of_per_view_values():
    a = _image()
    b = a.copy()
    b[0] += 0.1
    b[1] += 0.01
    assert psnr(a, b, space="linear") == pytest.approx(30.0, abs=1e-4)  # (20 + 40) / 2


def test_masked_psnr_ignores_unmasked_pixels():
    a = _image()
    b = a + 0.1
    mask = np.zeros(a.shape[:3], np.float32)
    mask[:, 4:20, 5:30] = 1.0
    b[mask < 0.5] = 0.0  # garbage outside the mask
    assert psnr(a, b, mask, space="linear") == pytest.approx(20.0, abs=1e-5)
    assert psnr(a, b, space="linear") < 20.0
    with pytest.raises(WarptexError):
        psnr(a, b, np.zeros(a.shape[:3]))


def test_srgb_space():
    np.testing.assert_allclose(linear_to_srgb(np.array([0.0, 0.0031308, 0.2140, 1.0, 2.0])),
                               [0.0, 0.04045, 0.5, 1.0, 1.0], atol=2e-4)
    a = _image()
    assert psnr(a, a + 0.1) == pytest.approx(psnr(linear_to_srgb(a), linear_to_srgb(a + 0.1),
                                                  space="linear"))
    with pytest.raises(WarptexError):
        psnr(a, a, space="gamma")


def test_ssim():
    a = _image()
    assert ssim(a, a) == pytest.approx(1.0)
    assert ssim(a, a, np.ones(a.shape[:3])) == pytest.approx(1.0)
    b = _image(seed=1)
    assert ssim(a, b) < 0.5
    # An all-ones mask gives exactly the unmasked mean.
    assert ssim(a, b, np.ones(a.shape[:3])) == pytest.approx(ssim(a, b), abs=1e-9)
    mask = np.zeros(a.shape[:3])
    mask[:, 8:24, 8:20] = 1.0
    c = a.copy()
    c[:, :, 28:] = b[:, :, 28:]  # differs only far from the mask
    assert ssim(a, c, mask) == pytest.approx(1.0)
    assert ssim(a, c) < 1.0


def test_flip():
    a = _image()
    assert flip(a, a) == pytest.approx(0.0, abs=1e-7)
    b = _image(seed=1)
    assert flip(a, b) > 0.05
    mask = np.zeros(a.shape[:3])
    mask[:, 8:24, 8:20] = 1.0
    c = a.copy()
    c[:, :, 36:] = b[:, :, 36:]
    assert flip(a, c, mask) < flip(a, c)
    assert flip(a[0, ..., :1], b[0, ..., :1]) > 0.0  # grey images


def test_texture_psnr():
    t = _image((16, 16, 3))
    valid = np.zeros((16, 16), bool)
    valid[2:10, 2:10] = True
    u = t + 0.1
    u[~valid] = 1.0
    assert texture_psnr(t, u, valid, space="linear") == pytest.approx(20.0, abs=1e-5)
    r = t[..., 0]
    assert texture_psnr(r, r + 0.1, space="linear") == pytest.approx(20.0, abs=1e-5)


def test_evaluate_views_keys():
    references = np.concatenate([_image(), np.ones((2, 32, 40, 1), np.float32)], -1)
    renders = references.copy()
    renders[..., :3] += 0.05
    masks = np.zeros((2, 32, 40))
    masks[:, 6:26, 6:34] = 1.0
    result = evaluate_views(renders, references, masks)
    assert set(result) == {"views", "psnr_masked", "psnr_full", "ssim_masked", "ssim_full",
                           "flip_masked", "flip_full"}
    assert result["views"] == 2
    assert all(isinstance(result[k], float) for k in result if k != "views")
    same = evaluate_views(references, references, masks)
    assert same["psnr_full"] == np.inf and same["ssim_full"] == pytest.approx(1.0)
    assert same["flip_masked"] == pytest.approx(0.0, abs=1e-7)
