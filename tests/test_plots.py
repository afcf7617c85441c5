import numpy as np
import pytest
from PIL import Image

from warptex.errors import WarptexError
from warptex.plots import (
    convergence_plot,
    deformation_grid_image,
    _upsample_bilinear,
    grid_node_positions,
    save_preview,
    srgb_encode,
    uncertainty_heatmap,
)


def _read(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _history(n=60, phases=("warm-up", "alignment", "refinement"), seed=0, psnr_every=5):
    rng = np.random.default_rng(seed)
    steps = list(range(n))
    loss = list(np.exp(-np.linspace(0, 4, n)) * (1 + 0.1 * rng.random(n)))
    phase = [phases[min(k * len(phases) // n, len(phases) - 1)] for k in steps]
    psnr = [20 + 15 * k / n if k % psnr_every == 0 else None for k in steps]
    return {"step": steps, "loss": loss, "phase": phase, "psnr": psnr, "lr": [0.01] * n}


def test_srgb_encode_matches_piecewise_formula():
    x = np.array([0.0, 0.001, 0.0031308, 0.18, 0.5, 1.0, 2.0, -1.0], np.float32)
    got = srgb_encode(x)
    assert got[0] == 0.0 and got[-1] == 0.0 and got[-2] == pytest.approx(1.0)
    assert got[1] == pytest.approx(0.01292, rel=1e-5)
    assert got[3] == pytest.approx(1.055 * 0.18 ** (1 / 2.4) - 0.055, rel=1e-5)
    assert got[5] == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.diff(got[:6]) >= 0)


def test_save_preview_size_encoding_and_alpha(tmp_path):
    h, w = 24, 40
    img = np.zeros((h, w, 4), np.float32)
    img[..., 0] = np.linspace(0, 1, w)[None, :]
    img[..., 3] = 1.0
    img[:, :10, 3] = 0.0  # transparent strip shows the checker
    out = save_preview(img, tmp_path / "p.png")
    disk = _read(tmp_path / "p.png")
    assert disk.shape == (h, w, 3) and np.array_equal(disk, out)
    assert disk[0, -1, 0] == 255
    # linear 0.18 gray encodes to ~118, not 46
    gray = save_preview(np.full((4, 4, 3), 0.18, np.float32), tmp_path / "g.png")
    assert abs(int(gray[0, 0, 0]) - 118) <= 1
    assert disk[:, :10].std() > 10  # checker, not flat
    assert not list(tmp_path.glob(".tmp-*"))


def test_save_preview_rejects_bad_shape(tmp_path):
    with pytest.raises(WarptexError):
        save_preview(np.zeros((4, 4, 2), np.float32), tmp_path / "x.png")


def test_uncertainty_heatmap_size_mask_and_content(tmp_path):
    h, w = 33, 47
    yy, xx = np.mgrid[0:h, 0:w]
    s = (xx / w * 6 - 3).astype(np.float32)
    mask = np.ones((h, w), bool)
    mask[:5] = False
    rgb = uncertainty_heatmap(s, tmp_path / "u.png", mask=mask)
    disk = _read(tmp_path / "u.png")
    assert disk.shape == (h, w, 3) and np.array_equal(disk, rgb)
    assert np.all(disk[:5] == 38)  # dark gray background
    assert disk[5:].std() > 20
    # magma: high uncertainty is brighter than low
    assert disk[10, -1].astype(int).sum() > disk[10, 0].astype(int).sum() + 200
    sigma = uncertainty_heatmap(s, tmp_path / "s.png", value="sigma", vmin=0.0, vmax=5.0)
    assert sigma.shape == (h, w, 3)


def test_uncertainty_heatmap_constant_and_all_masked(tmp_path):
    rgb = uncertainty_heatmap(np.zeros((8, 9), np.float32), tmp_path / "c.png")
    assert rgb.shape == (8, 9, 3)
    rgb = uncertainty_heatmap(np.zeros((8, 9), np.float32), tmp_path / "m.png", mask=np.zeros((8, 9)))
    assert np.all(rgb == 38)
    with pytest.raises(WarptexError):
        uncertainty_heatmap(np.zeros((8, 9)), tmp_path / "bad.png", mask=np.zeros((9, 8)))


def test_grid_nodes_align_corners():
    nodes = grid_node_positions(4, 8, 64, 128)
    assert nodes.shape == (4, 8, 2)
    assert nodes[0, 0].tolist() == [0.5, 0.5]
    assert nodes[-1, -1].tolist() == [127.5, 63.5]


def test_magnitude_upsampling_matches_deformation_reference():
    reference = pytest.importorskip("warptex.reference.deformation")
    grid = np.random.default_rng(3).normal(size=(5, 5, 2))
    ours = _upsample_bilinear(grid, 17, 23)
    theirs = reference.upsample_grid_dense(grid[None], 17, 23)[0]
    np.testing.assert_allclose(ours, theirs, atol=1e-5)


def test_deformation_grid_image(tmp_path):
    h, w, g = 48, 64, 8
    yy, xx = np.mgrid[0:g, 0:g]
    grid = np.stack([np.sin(yy / 2.0), np.cos(xx / 2.0)], -1).astype(np.float32) * 2.0
    bg = np.random.default_rng(0).random((h, w, 3)).astype(np.float32)
    plain = deformation_grid_image(grid, h, w, tmp_path / "g.png")
    disk = _read(tmp_path / "g.png")
    assert disk.shape == (h, w, 3) and np.array_equal(disk, plain)
    assert disk.std() > 10
    over = deformation_grid_image(grid, h, w, tmp_path / "g2.png", background=bg, scale=3.0,
                                  show_magnitude=True)
    assert over.shape == (h, w, 3) and not np.array_equal(over, plain)
    # offsets move the lines: a zero grid draws differently
    zero = deformation_grid_image(np.zeros_like(grid), h, w, tmp_path / "g3.png")
    assert not np.array_equal(zero, plain)
    with pytest.raises(WarptexError):
        deformation_grid_image(grid, h, w, tmp_path / "bad.png", background=bg[:10])


def test_convergence_plot_single_run_with_phases(tmp_path):
    path = convergence_plot(_history(), tmp_path / "c.png", title="multi-phase")
    img = _read(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img.std() > 10


def test_convergence_plot_two_runs_overlaid(tmp_path):
    runs = {
        "single-phase": _history(phases=("joint",), seed=1),
        "multi-phase": _history(seed=2),
    }
    a = _read(convergence_plot(runs, tmp_path / "two.png", title="plain vs multiphase"))
    b = _read(convergence_plot(runs["multi-phase"], tmp_path / "one.png", title="plain vs multiphase"))
    assert a.shape == b.shape and not np.array_equal(a, b)


def test_convergence_plot_without_psnr_and_bad_lengths(tmp_path):
    hist = {"step": [0, 1, 2], "loss": [1.0, 0.0, 0.5]}  # zero loss cannot go on a log axis
    assert _read(convergence_plot(hist, tmp_path / "n.png")).std() > 5
    with pytest.raises(WarptexError, match="loss"):
        convergence_plot({"step": [0, 1], "loss": [1.0]}, tmp_path / "b.png")
