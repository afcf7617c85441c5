"""warptex.initialization: shading-aware back-projection and the start-texture methods (CPU)."""
import numpy as np
import pytest

from warptex.cameras import fibonacci_cameras
from warptex.engine import Renderer
from warptex.errors import WarptexError
from warptex.initialization import BackprojectConfig, backproject, initial_textures
from warptex.metrics import texture_psnr
from warptex.procedural import default_scene, island_rects
from warptex.synthetic import make_case
from warptex.textures import Textures

SIZE = 64


@pytest.fixture(scope="module")
def scene():
    return default_scene(texture_size=SIZE, stand=False)


def islands(size=SIZE):
    mask = np.zeros((size, size), bool)
    for x0, y0, side in island_rects(size):
        mask[y0 : y0 + side, x0 : x0 + side] = True
    return mask


def grey_start(scene):
    """The true roughness / metallic with a flat 0.5 base colour, so unseen texels are visible."""
    start = Textures.from_scene(scene)
    start.image("base_color", 0)[...] = 0.5
    return start


@pytest.mark.parametrize("shader", ["lambert", "standard"])
def test_backproject_recovers_base_color(scene, device, shader):
    engine = Renderer(scene, shader=shader, device=device)
    center, radius = scene.bounding_sphere()
    cams = fibonacci_cameras(center, radius, 8, 96, 96)
    true = Textures.from_scene(scene)
    targets = engine.render_numpy(cams, true)[..., :3]
    start = grey_start(scene)
    result = backproject(engine, cams, targets, None, start)
    base, count = result.base_color[0], result.seen_count[0]
    truth = true.image("base_color", 0)
    assert base.shape == truth.shape and count.shape == (SIZE, SIZE)
    assert count.max() <= len(cams)
    seen2 = (count >= 2) & islands()
    assert seen2.sum() > 0.9 * islands().sum()
    psnr = texture_psnr(base, truth, seen2)
    flat = texture_psnr(np.full_like(truth, 0.5), truth, seen2)
    assert psnr > 25.0 and psnr > flat + 10.0, (psnr, flat)
    # texels no view votes for keep the start value exactly
    unseen = count == 0
    assert unseen.sum() > 0
    np.testing.assert_array_equal(base[unseen], 0.5)


def test_backproject_standard_degraded_start(scene, device):
    """Clean targets, but roughness / metallic of the probe renders from the degraded start."""
    engine = Renderer(scene, shader="standard", device=device)
    case = make_case(engine, views=12, resolution=96, heldout=1)
    result = backproject(engine, case.train, case.clean_train[..., :3], None, case.start_textures)
    seen2 = (result.seen_count[0] >= 2) & islands()
    truth = case.true_textures.image("base_color", 0)
    psnr = texture_psnr(result.base_color[0], truth, seen2)
    assert psnr > 25.0
    assert psnr > texture_psnr(case.start_textures.image("base_color", 0), truth, seen2) + 5.0


def test_masks_and_average_mode(scene, device):
    engine = Renderer(scene, shader="lambert", device=device)
    center, radius = scene.bounding_sphere()
    cams = fibonacci_cameras(center, radius, 4, 64, 64)
    targets = engine.render_numpy(cams)[..., :3]
    start = grey_start(scene)
    nothing = backproject(engine, cams, targets, np.zeros(targets.shape[:3], np.float32), start)
    np.testing.assert_array_equal(nothing.base_color[0], start.image("base_color", 0))
    assert nothing.seen_count[0].max() == 0
    avg = backproject(engine, cams, targets, None, start, BackprojectConfig(solve="average", robust_iterations=0))
    ls = backproject(engine, cams, targets, None, start)
    np.testing.assert_array_equal(avg.seen_count[0], ls.seen_count[0])
    assert np.isfinite(avg.base_color[0]).all() and avg.base_color[0].min() >= 0 and avg.base_color[0].max() <= 1
    with pytest.raises(WarptexError):
        backproject(engine, cams, targets[:2], None, start)


def test_initial_textures_methods(scene, device):
    engine = Renderer(scene, shader="lambert", device=device)
    center, radius = scene.bounding_sphere()
    cams = fibonacci_cameras(center, radius, 4, 64, 64)
    targets = engine.render_numpy(cams)[..., :3]
    asset = initial_textures(engine, cams, targets, method="asset")
    for name in asset.keys():
        np.testing.assert_array_equal(asset[name], engine.textures[name])
        assert asset[name] is not engine.textures[name]
    flat = initial_textures(engine, cams, targets, method="flat")
    assert all((flat[name] == 0.5).all() for name in flat.keys())
    start = grey_start(scene)
    start.data["roughness"][:] = 0.3
    init = initial_textures(engine, cams, targets, method="backproject", start=start)
    np.testing.assert_array_equal(init["roughness"], start["roughness"])
    np.testing.assert_array_equal(start.image("base_color", 0), 0.5)  # start is not modified
    assert texture_psnr(init.image("base_color", 0), engine.textures.image("base_color", 0), islands()) > \
        texture_psnr(start.image("base_color", 0), engine.textures.image("base_color", 0), islands()) + 5
    with pytest.raises(WarptexError):
        initial_textures(engine, cams, targets, method="nope")
