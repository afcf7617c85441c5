"""The host side of moving views into their cameras (warptex/reframe.py): recentring's shift,
the grids carried to a reframed camera, and the reframing found on the silhouettes."""
import numpy as np
import pytest

from warptex.cameras import fibonacci_cameras
from warptex.reference.deformation import upsample_grid_dense
from warptex.reframe import carry_offsets, inverse_maps, node_positions, reframing_of

H, W, G = 48, 64, 6


@pytest.fixture
def cameras():
    return fibonacci_cameras([0.0, 0.0, 0.0], 1.0, 4, W, H)


def _similarity_grids(cameras, shift, zoom, roll):
    """The grids [V,G,G,2] that align targets drawn through cameras.reframed(...): u = m(x) - x."""
    m = cameras.image_map(cameras.reframed(shift, zoom, roll))
    x = node_positions(H, W, G)
    return np.einsum("vij,abj->vabi", m[:, :, :2], x) + m[:, None, None, :, 2] - x[None], m


def test_a_similarity_grid_carried_to_its_reframing_has_nothing_left(cameras, rng):
    """The grids that align targets drawn through reframed cameras, carried to those cameras,
    are 0: the reframed camera draws what the grid did."""
    V = len(cameras)
    shift, zoom, roll = rng.normal(0, 2, (V, 2)), 1 + rng.normal(0, 0.04, V), rng.normal(0, 0.05, V)
    offsets, m = _similarity_grids(cameras, shift, zoom, roll)
    np.testing.assert_allclose(carry_offsets(offsets, m, H, W), 0.0, atol=3e-3)


def test_the_shift_is_the_fields_mean_over_covered_pixels(cameras, rng):
    """Recentring's shift is the coverage-weighted mean of the upsampled field (the field is
    bilinear in the nodes, so the node weights make it exact); what it leaves is the nodes' RMS
    about that mean; what the camera carries is measured from the caller's cameras (after a
    reframing on the silhouettes, that one too)."""
    from warptex.reframe import fit_shift, node_weights

    V = len(cameras)
    nodes = rng.normal(0.0, 1.5, (V, G, G, 2)).astype(np.float32)
    coverage = (rng.random((V, H, W)) > 0.4).astype(np.float64)
    moved, size, residual, carried = fit_shift(cameras, cameras, nodes, node_weights(coverage, G))
    dense = upsample_grid_dense(nodes, H, W)
    mean = (dense * coverage[..., None]).sum((1, 2)) / coverage.sum((1, 2))[:, None]
    shift, zoom, roll = reframing_of(cameras, moved)
    np.testing.assert_allclose(shift, mean, atol=1e-4)
    assert (zoom == 1).all() and not roll.any()
    np.testing.assert_allclose(size, np.linalg.norm(mean, axis=1), atol=1e-6)
    spread = np.sqrt((((dense - mean[:, None, None]) ** 2).sum(-1) * coverage).sum((1, 2)) / coverage.sum((1, 2)))
    # Over the nodes: at least the pixels' RMS (each pixel is a convex mix of its nodes).
    assert (residual >= spread - 1e-9).all() and (residual < 2 * spread).all()
    np.testing.assert_allclose(carried, np.linalg.norm(mean, axis=1), atol=1e-4)
    earlier = cameras.reframed(rng.normal(0, 1, (V, 2)))
    _, _, _, total = fit_shift(earlier, cameras, nodes, node_weights(coverage, G))
    np.testing.assert_allclose(total, np.linalg.norm(earlier.intrinsics()[:, 2:] - cameras.intrinsics()[:, 2:] + mean,
                                                     axis=1), atol=1e-3)


def test_carry_keeps_the_alignment(cameras, rng):
    """A general grid carried through a reframing and back is the grid it was (to the bilinear
    resampling of a smooth field), the dense warp it makes agrees with the composition, and a
    view whose map is the identity keeps its offsets bit for bit."""
    V = len(cameras)
    smooth = np.cumsum(np.cumsum(rng.normal(0, 0.1, (V, G, G, 2)), 1), 2).astype(np.float32)
    _, m = _similarity_grids(cameras, rng.normal(0, 1, (V, 2)), 1 + rng.normal(0, 0.02, V), rng.normal(0, 0.02, V))
    m[3] = np.eye(2, 3)
    there = carry_offsets(smooth, m, H, W)
    assert np.array_equal(there[3], smooth[3])
    # Pixel y under the new camera reads the target where pixel m^-1(y) read it before.
    ys, xs = np.mgrid[8:40:5, 8:56:5].astype(np.float64)
    y = np.stack([xs, ys], -1).reshape(-1, 2)
    back = np.einsum("vij,nj->vni", inverse_maps(m)[:, :, :2], y) + inverse_maps(m)[:, None, :, 2]
    dense_before, dense_after = upsample_grid_dense(smooth, H, W), upsample_grid_dense(there, H, W)
    for v in range(V):
        b = np.rint(back[v]).astype(int)
        ok = (b[:, 0] >= 0) & (b[:, 0] < W) & (b[:, 1] >= 0) & (b[:, 1] < H)
        before = b[ok] + dense_before[v, b[ok, 1], b[ok, 0]]
        after = y[ok] + dense_after[v, y[ok, 1].astype(int), y[ok, 0].astype(int)]
        # m^-1 lands off the pixel grid: the rounding moves the field by up to half a pixel's slope.
        np.testing.assert_allclose(after - (back[v][ok] - b[ok]), before, atol=0.15)
    home = carry_offsets(there, inverse_maps(m), H, W)
    interior = np.s_[:, 1:-1, 1:-1]
    np.testing.assert_allclose(home[interior], smooth[interior], atol=0.1)


@pytest.fixture(scope="module")
def engine():
    from warptex.engine import Renderer
    from warptex.lights import default_light_rig
    from warptex.procedural import default_scene

    # With its stand the asset's outline is not round: a zoom is told from an erosion.
    return Renderer(default_scene(texture_size=48, stand=True), shader="lambert", device="cpu",
                    lights=default_light_rig("none"))


def test_silhouettes_find_the_reframing_and_leave_other_masks(engine):
    """A target silhouette drawn through a reframed camera is found to a fraction of a pixel:
    shifted and zoomed 6% or turned (Gauss-Newton on the blurred outlines, with an erosion as a
    nuisance), shifted 2 px with `similarity` off (the centroids alone). A silhouette that is
    the rendered one, a mask of the whole frame, and the rendered one eroded or dilated by a
    pixel (a matte's usual error, which on a round outline reads as a zoom) move nothing."""
    from scipy.ndimage import binary_dilation, binary_erosion

    from warptex.reframe import fit_silhouettes

    cams = fibonacci_cameras(*engine.scene.bounding_sphere(), 4, 64, 64)
    coverage_of = lambda c: engine.uv_map(c).coverage.numpy().reshape(len(c), 64, 64)
    shift = np.array([[2.0, 0.0], [0.0, 0.0], [-1.4, 1.4], [0.0, 0.0]])
    zoom = np.array([1.0, 1.0, 0.94, 1.0])
    roll = np.array([0.0, 0.0, 0.0, -0.06])
    found = fit_silhouettes(coverage_of, cams, coverage_of(cams.reframed(shift, zoom, roll)), similarity=True)
    got_shift, got_zoom, got_roll = reframing_of(cams, found)
    np.testing.assert_allclose(got_shift, shift, atol=0.2)
    np.testing.assert_allclose(got_zoom, zoom, atol=5e-3)
    np.testing.assert_allclose(got_roll, roll, atol=0.015)
    assert got_zoom[1] == 1.0 and not got_shift[1].any() and got_roll[1] == 0.0  # it already matched
    found = fit_silhouettes(coverage_of, cams, coverage_of(cams.reframed(shift)), similarity=False)
    got_shift, got_zoom, got_roll = reframing_of(cams, found)
    np.testing.assert_allclose(got_shift, shift, atol=0.15)
    assert (got_zoom == 1).all() and not got_roll.any()
    own = coverage_of(cams)
    for similarity in (False, True):
        assert fit_silhouettes(coverage_of, cams, own, similarity=similarity) is cams
        assert fit_silhouettes(coverage_of, cams, np.ones((4, 64, 64)), similarity=similarity) is cams
        for change in (binary_erosion, binary_dilation):
            edged = np.stack([change(m > 0.5) for m in own]).astype(np.float32)
            assert fit_silhouettes(coverage_of, cams, edged, similarity=similarity) is cams


def _ellipse(n, zoom=1.0, roll=0.0, shift=(0.0, 0.0)):
    """A silhouette [n,n] of an ellipse and a disc, drawn through a similarity about the image centre
    (the principal point of fibonacci_cameras): content at x lands at c + shift + zoom R (x - c)."""
    ys, xs = np.mgrid[0:n, 0:n].astype(np.float64)
    c = n / 2 - 0.5
    px, py = xs - c - shift[0], ys - c - shift[1]
    qx = (np.cos(roll) * px + np.sin(roll) * py) / zoom + c
    qy = (-np.sin(roll) * px + np.cos(roll) * py) / zoom + c
    body = ((qx - 0.4 * n) / (0.22 * n)) ** 2 + ((qy - 0.55 * n) / (0.1 * n)) ** 2 < 1
    head = (qx - 0.62 * n) ** 2 + (qy - 0.35 * n) ** 2 < (0.08 * n) ** 2  # not round: a zoom shows
    return (body | head).astype(np.float32)


def test_outline_fit_is_the_same_on_larger_views():
    """Views larger than SILHOUETTE_FIT_SIDE are averaged down before the outline fit: a 512 px
    pair gives the 128 px pair's zoom and roll, and its shift in its own (4x) pixels; an
    eroded silhouette reads as no zoom."""
    from warptex.reframe import boundary_reframing

    found = {}
    for n in (128, 512):
        cams = fibonacci_cameras([0.0, 0.0, 0.0], 1.0, 1, n, n)
        truth = _ellipse(n, 1.03, 0.04, (n / 128, -0.5 * n / 128))
        found[n] = boundary_reframing(cams, _ellipse(n)[None], truth[None], 3.0)
        assert abs(found[n][1][0] - 1.03) < 0.01 and abs(found[n][2][0] - 0.04) < 0.01, found[n]
    np.testing.assert_allclose(found[512][0], 4 * found[128][0], atol=0.4)
    np.testing.assert_allclose(found[512][1:], found[128][1:], atol=0.01)  # one linear step each
    from scipy.ndimage import binary_erosion

    own = _ellipse(128)
    cams = fibonacci_cameras([0.0, 0.0, 0.0], 1.0, 1, 128, 128)
    shift, zoom, roll = boundary_reframing(cams, own[None], binary_erosion(own > 0.5)[None].astype(np.float32), 3.0)
    assert abs(zoom[0] - 1.0) < 2e-3 and abs(roll[0]) < 2e-3 and np.abs(shift).max() < 0.2


def test_reframing_in_threads_is_the_fit_a_view_at_a_time(monkeypatch):
    """The silhouette fits run the views in threads (threads.in_threads): the same numbers as one
    view after another, for the centroid shifts, the outline fit and the mismatch."""
    import warptex.threads as threads
    from warptex.reframe import boundary_reframing, centroid_shifts
    from warptex.silhouettes import Silhouettes

    n = 96
    coverage = np.stack([_ellipse(n), _ellipse(n, 1.02), _ellipse(n, 1.0, 0.03), np.zeros((n, n), np.float32)])
    masks = np.stack([_ellipse(n, 1.0, 0.0, (2.0, -1.0)), _ellipse(n, 0.97, 0.02), _ellipse(n), _ellipse(n)])
    cams = fibonacci_cameras([0.0, 0.0, 0.0], 1.0, 4, n, n)

    def fits():
        return (centroid_shifts(coverage, masks), *boundary_reframing(cams, coverage, masks, 1.5),
                Silhouettes.of_arrays(coverage, masks).mismatch)

    threaded = fits()
    monkeypatch.setattr(threads, "in_threads", lambda work, count: [work(i) for i in range(count)])
    for a, b in zip(threaded, fits()):
        assert np.array_equal(a, b)
    assert np.abs(threaded[0][0]).max() > 0.5 and threaded[0][3].tolist() == [0.0, 0.0]  # the fits did move
