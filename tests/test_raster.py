"""The tile rasterizer and G-buffer kernels against the numpy reference and analytic geometry."""
import numpy as np
import pytest
import warp as wp

from warptex.rasterizer import TileRasterizer, gbuffer
from warptex.reference import raster as ref


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """world_to_camera [4,4] float32 of an OpenGL camera at `eye` looking at `target`."""
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    c2w = np.eye(4)
    c2w[:3, 0], c2w[:3, 1], c2w[:3, 2], c2w[:3, 3] = right, np.cross(back, right), back, eye
    return np.linalg.inv(c2w).astype(np.float32)


def rasterize(device, positions, triangles, w2c, intr, width, height, near=0.1, far=100.0, cull=False, tile_size=16):
    """Warp visibility buffer as numpy: triangle [V,H,W], barycentric [V,H,W,2], depth, count."""
    rast = TileRasterizer(device, tile_size)
    pos = wp.array(np.asarray(positions, np.float32), dtype=wp.vec3, device=device)
    tri = wp.array(np.asarray(triangles, np.int32), dtype=wp.vec3i, device=device)
    vis = rast.rasterize(pos, tri, w2c, intr, width, height, near, far, cull_backfaces=cull)
    shape = (len(w2c), height, width)
    out = dict(triangle=vis.triangle.numpy().reshape(shape), barycentric=vis.barycentric.numpy().reshape(*shape, 2),
               depth=vis.depth.numpy().reshape(shape), count=rast.coverage_count.numpy().reshape(shape))  # fmt: skip
    return out, vis, (pos, tri)


def camera_rays_world(w2c, intr, width, height, offset=(0.5, 0.5)):
    """Camera centre [3] and world ray directions [H,W,3] (scaled so depth = ray parameter)."""
    c2w = np.linalg.inv(w2c.astype(np.float64))
    fx, fy, cx, cy = intr.astype(np.float64)
    x, y = np.meshgrid(np.arange(width) + offset[0], np.arange(height) + offset[1])
    r = np.stack([(x - cx) / fx, -(y - cy) / fy, -np.ones_like(x)], -1)
    return c2w[:3, 3], r @ c2w[:3, :3].T


def plane_uv(origin, e1, e2, center, dirs):
    """Analytic ray / parallelogram intersection: uv [...,2] with X = origin + u e1 + v e2, depth [...]."""
    a = np.stack([np.broadcast_to(e1, dirs.shape), np.broadcast_to(e2, dirs.shape), -dirs], -1)
    sol = np.linalg.solve(a, np.broadcast_to(center - origin, dirs.shape)[..., None])[..., 0]
    return sol[..., :2], sol[..., 2]


def random_scene(rng, num_triangles=40):
    centers = rng.uniform([-1.0, -0.8, -3.5], [1.0, 0.8, -0.4], (num_triangles, 1, 3))
    positions = (centers + rng.normal(0.0, 0.6, (num_triangles, 3, 3))).reshape(-1, 3).astype(np.float32)
    triangles = np.arange(3 * num_triangles, dtype=np.int32).reshape(-1, 3)
    w2c = np.stack([np.eye(4, dtype=np.float32), look_at((0.4, 0.3, 0.5), (0.0, 0.0, -2.0))])
    intr = np.array([[50, 50, 32, 24], [45, 55, 30.5, 25.25]], np.float32)
    return positions, triangles, w2c, intr


def assert_matches_reference(got, want, interpolation, intr, tol=1e-5):
    assert np.array_equal(got["triangle"] >= 0, want["triangle"] >= 0)
    assert np.array_equal(got["count"], want["count"])
    diff = np.argwhere(got["triangle"] != want["triangle"])
    for v, y, x in diff:  # only depth near-ties (float32 test vs float64 reference) may differ
        r = ref.pixel_rays(intr[v], got["triangle"].shape[2], got["triangle"].shape[1])[y, x]
        d_got = 1.0 / (interpolation[v, got["triangle"][v, y, x], 0] @ r)
        d_want = 1.0 / (interpolation[v, want["triangle"][v, y, x], 0] @ r)
        assert abs(d_got - d_want) <= tol * d_want
    same = (got["triangle"] == want["triangle"]) & (got["triangle"] >= 0)
    np.testing.assert_allclose(got["depth"][same], want["depth"][same], rtol=tol, atol=tol)
    np.testing.assert_allclose(got["barycentric"][same], want["barycentric"][same], atol=tol)
    assert np.isinf(got["depth"][got["triangle"] < 0]).all()
    assert (got["barycentric"][got["triangle"] < 0] == 0).all()
    return len(diff)


@pytest.mark.parametrize("cull", [False, True])
def test_random_triangles_match_reference(device, rng, cull):
    positions, triangles, w2c, intr = random_scene(rng)
    depth = -ref.transform(positions, w2c)[:, triangles, 2]
    near = 0.5
    assert ((depth < near).any(-1) & (depth >= near).any(-1)).sum() >= 5  # some cross the near plane
    want = ref.rasterize(positions, triangles, w2c, intr, 64, 48, near, 100.0, cull)
    for tile_size in (8, 16):
        got, _, _ = rasterize(device, positions, triangles, w2c, intr, 64, 48, near, 100.0, cull, tile_size)
        assert_matches_reference(got, want, want["interpolation"], intr)
    assert (want["triangle"] >= 0).mean() > 0.5 and (want["count"] > 1).any()  # overlaps exercised
    # a resolution that is no multiple of the tile size
    want = ref.rasterize(positions, triangles, w2c, intr, 61, 37, near, 100.0, cull)
    got, _, _ = rasterize(device, positions, triangles, w2c, intr, 61, 37, near, 100.0, cull, 16)
    assert_matches_reference(got, want, want["interpolation"], intr)


def test_dropped_and_empty(device):
    # one triangle entirely behind the near plane, one entirely beyond far, then no triangles at all
    positions = np.array([[-1, -1, -0.05], [1, -1, -0.05], [0, 1, -0.05],
                          [-1, -1, -50], [1, -1, -50], [0, 1, -50]], np.float32)  # fmt: skip
    w2c = np.eye(4, dtype=np.float32)[None]
    intr = np.array([[32, 32, 16, 16]], np.float32)
    for triangles in (np.array([[0, 1, 2], [3, 4, 5]], np.int32), np.zeros((0, 3), np.int32)):
        got, _, _ = rasterize(device, positions, triangles, w2c, intr, 32, 32, near=0.1, far=10.0)
        assert (got["triangle"] == -1).all() and np.isinf(got["depth"]).all() and (got["count"] == 0).all()


def test_gbuffer_matches_reference(device, rng):
    positions, triangles, w2c, intr = random_scene(rng)
    num_triangles = len(triangles)
    corner_uvs = rng.uniform(-1.0, 2.0, (num_triangles, 3, 2)).astype(np.float32)
    normals = rng.normal(size=(num_triangles, 3, 3))
    normals = (normals / np.linalg.norm(normals, axis=-1, keepdims=True)).astype(np.float32)
    material_ids = rng.integers(0, 3, num_triangles).astype(np.int32)
    has_uv = rng.uniform(size=num_triangles) < 0.8
    corner_uvs[~has_uv] = 0.0
    centers = np.linalg.inv(w2c.astype(np.float64))[:, :3, 3].astype(np.float32)
    got, vis, (pos, tri) = rasterize(device, positions, triangles, w2c, intr, 64, 48, 0.5)
    gb = gbuffer(vis, pos, tri, wp.array(corner_uvs.reshape(-1, 2), dtype=wp.vec2, device=device),
                 wp.array(normals.reshape(-1, 3), dtype=wp.vec3, device=device),
                 wp.array(material_ids, dtype=wp.int32, device=device),
                 wp.array(has_uv.astype(np.int32), dtype=wp.int32, device=device),
                 wp.array(centers, dtype=wp.vec3, device=device), w2c, intr)  # fmt: skip
    want = ref.gbuffer(got["triangle"], got["barycentric"].astype(np.float64), got["depth"], positions, triangles,
                       corner_uvs, normals, material_ids, has_uv, centers, w2c, intr)  # fmt: skip
    shape = got["triangle"].shape
    g = {k: getattr(gb, k).numpy().reshape(*shape, -1) for k in ("position", "normal", "uv", "uv_dx", "uv_dy")}
    assert np.array_equal(gb.triangle.numpy().reshape(shape), got["triangle"])
    assert np.array_equal(gb.material.numpy().reshape(shape), want["material"])
    np.testing.assert_array_equal(gb.depth.numpy().reshape(shape), got["depth"])
    for key, tol in (("position", 1e-5), ("normal", 1e-4), ("uv", 1e-5)):
        np.testing.assert_allclose(g[key], want[key], atol=tol, err_msg=key)
    for key in ("uv_dx", "uv_dy"):
        np.testing.assert_allclose(g[key], want[key], rtol=1e-3, atol=1e-5, err_msg=key)
    covered = got["triangle"] >= 0
    no_uv = covered & ~has_uv[np.maximum(got["triangle"], 0)]
    assert no_uv.any() and (g["uv"][no_uv] == 0).all() and (g["uv_dx"][no_uv] == 0).all()
    assert (want["material"][no_uv] >= 0).all()
    assert (g["normal"][~covered] == 0).all() and (gb.material.numpy().reshape(shape)[~covered] == -1).all()


def grid_mesh(xs, ys, z, rng=None, jitter=0.0, z_jitter=0.0):
    """(len(xs) x len(ys)) vertex grid split into triangles with alternating diagonals."""
    gx, gy = np.meshgrid(xs, ys)
    pos = np.stack([gx, gy, np.full_like(gx, z)], -1)
    if rng is not None:
        interior = (slice(1, -1), slice(1, -1))
        cell = abs(xs[1] - xs[0])
        pos[interior + (slice(0, 2),)] += rng.uniform(-jitter, jitter, pos[interior + (slice(0, 2),)].shape) * cell
        pos[interior + (2,)] += rng.uniform(-z_jitter, z_jitter, pos[interior + (2,)].shape)
    n = len(xs)
    tris = []
    for j in range(len(ys) - 1):
        for i in range(n - 1):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 else [(a, b, d), (b, c, d)]
    return pos.reshape(-1, 3).astype(np.float32), np.array(tris, np.int32)


@pytest.mark.parametrize("variant", ["aligned", "perturbed"])
def test_grid_is_watertight(device, rng, variant):
    intr = np.array([[32, 32, 32, 32]], np.float32)
    if variant == "aligned":
        # vertices and axis edges exactly on pixel centres, diagonals through pixel centres: every tie
        px = -3.5 + 6.0 * np.arange(13)
        positions, triangles = grid_mesh((px - 32) / 32, (32 - px) / 32, -1.0)
        w2c = np.eye(4, dtype=np.float32)[None]
    else:
        positions, triangles = grid_mesh(np.linspace(-4, 4, 13), np.linspace(-4, 4, 13), -2.0, rng, 0.3, 0.05)
        w2c = np.stack([np.eye(4, dtype=np.float32), look_at((0.3, -0.2, 0.0), (0.5, 0.2, -2.0))])
        intr = np.repeat(intr, 2, 0)
    got, _, _ = rasterize(device, positions, triangles, w2c, intr, 64, 64)
    assert (got["count"] == 1).all(), np.unique(got["count"], return_counts=True)
    assert (got["triangle"] >= 0).all()
    want = ref.rasterize(positions, triangles, w2c, intr, 64, 64, 0.1, 100.0)
    assert (want["count"] == 1).all()
    assert np.array_equal(got["triangle"], want["triangle"])


def test_perspective_correct_uv_and_derivatives(device):
    origin = np.array([-0.9, -0.6, -2.2])
    e1 = np.array([1.6, 0.2, -0.9])
    e2 = np.array([0.1, 1.3, -1.1])
    corners = np.stack([origin, origin + e1, origin + e1 + e2, origin + e2]).astype(np.float32)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    corner_uvs = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], np.float32)
    w2c = look_at((0.3, 0.2, 0.5), (0.0, 0.1, -2.5))[None]
    intr = np.array([[70, 70, 31.5, 32.5]], np.float32)
    got, vis, (pos, tri) = rasterize(device, corners, triangles, w2c, intr, 64, 64)
    center, dirs = camera_rays_world(w2c[0], intr[0], 64, 64)
    centers = wp.array(center[None].astype(np.float32), dtype=wp.vec3, device=device)
    normals = np.broadcast_to(np.cross(e1, e2), (2, 3, 3)).astype(np.float32)
    gb = gbuffer(vis, pos, tri, wp.array(corner_uvs.reshape(-1, 2), dtype=wp.vec2, device=device),
                 wp.array(normals.reshape(-1, 3), dtype=wp.vec3, device=device),
                 wp.array(np.zeros(2, np.int32), dtype=wp.int32, device=device),
                 wp.array(np.ones(2, np.int32), dtype=wp.int32, device=device), centers, w2c, intr)  # fmt: skip

    uv_true, depth_true = plane_uv(origin, e1, e2, center, dirs)
    inside = (uv_true > 1e-3).all(-1) & (uv_true < 1 - 1e-3).all(-1)
    outside = (uv_true < -1e-3).any(-1) | (uv_true > 1 + 1e-3).any(-1)
    covered = got["triangle"][0] >= 0
    assert inside.sum() > 600 and covered[inside].all() and not covered[outside].any()
    uv = gb.uv.numpy().reshape(64, 64, 2)
    np.testing.assert_allclose(uv[covered], uv_true[covered], atol=2e-5)
    np.testing.assert_allclose(got["depth"][0][covered], depth_true[covered], rtol=1e-5)
    h = 1e-3
    def uv_at(offset):
        return plane_uv(origin, e1, e2, center, camera_rays_world(w2c[0], intr[0], 64, 64, offset)[1])[0]

    for key, (ox, oy) in (("uv_dx", (h, 0)), ("uv_dy", (0, h))):
        fd = (uv_at((0.5 + ox, 0.5 + oy)) - uv_at((0.5 - ox, 0.5 - oy))) / (2 * h)  # analytic mapping's FD
        d = getattr(gb, key).numpy().reshape(64, 64, 2)
        scale = np.abs(fd[covered]).max()
        np.testing.assert_allclose(d[covered], fd[covered], atol=1e-4 * scale, err_msg=key)
        assert scale > 1e-3  # the derivative really varies across the tilted quad
    assert np.std(np.linalg.norm(gb.uv_dx.numpy().reshape(64, 64, 2)[covered], axis=-1)) > 1e-4


def test_quad_crossing_near_plane(device):
    # ground quad from behind the camera to far in front, seen from above at a steep angle
    a, b, c, d = (-4, 0, 3), (4, 0, 3), (4, 0, -8), (-4, 0, -8)
    positions = np.array([a, b, c, d], np.float32)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    w2c = look_at((0.0, 1.0, 0.0), (0.0, 1.0 - np.tan(np.radians(40.0)), -1.0))[None]
    intr = np.array([[32, 32, 32, 32]], np.float32)
    near, far = 0.9, 100.0
    got, vis, _ = rasterize(device, positions, triangles, w2c, intr, 64, 64, near, far)

    def analytic(offset):
        center, dirs = camera_rays_world(w2c[0], intr[0], 64, 64, offset)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -center[1] / dirs[..., 1]  # y = 0 plane; ray parameter = camera depth
        hit = center + t[..., None] * dirs
        ok = (t > 0) & (np.abs(hit[..., 0]) <= 4) & (hit[..., 2] <= 3) & (hit[..., 2] >= -8)
        return ok & (t >= near) & (t <= far), ok & (t < near), t, hit

    vis_true, clipped, depth_true, hit = analytic((0.5, 0.5))
    assert clipped.sum() > 50 and vis_true.sum() > 500  # the near plane really cuts the image
    stable = np.ones_like(vis_true)
    for off in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)):
        stable &= analytic(off)[0] == vis_true
    covered = got["triangle"][0] >= 0
    assert np.array_equal(covered[stable], vis_true[stable])
    assert (got["count"] <= 1).all()  # the two clipped halves of each triangle never overlap
    # nothing garbage: finite depth at or beyond near (snapping tolerance), sane barycentrics
    dep = got["depth"][0][covered]
    assert np.isfinite(dep).all() and (dep >= near * (1 - 1e-3)).all()
    bary = got["barycentric"][0][covered]
    b = np.concatenate([bary, 1 - bary.sum(-1, keepdims=True)], -1)
    assert (b > -1e-3).all() and (b < 1 + 1e-3).all()
    both = covered & vis_true
    np.testing.assert_allclose(got["depth"][0][both], depth_true[both], rtol=1e-5)
    # world position from the original (unclipped) triangle's barycentrics
    w = positions[triangles[got["triangle"][0][both]]]
    bb = got["barycentric"][0][both]
    pos = (1 - bb.sum(-1))[:, None] * w[:, 0] + bb[:, :1] * w[:, 1] + bb[:, 1:] * w[:, 2]
    np.testing.assert_allclose(pos, hit[both], atol=1e-4)
    want = ref.rasterize(positions, triangles, w2c, intr, 64, 64, near, far)
    assert_matches_reference(got, want, want["interpolation"], intr)


def test_backface_culling(device):
    # left triangle counter-clockwise as seen from the camera (front), right one clockwise (back)
    positions = np.array([[-1.0, -0.5, -2], [-0.1, -0.5, -2], [-0.5, 0.5, -2],
                          [0.1, -0.5, -2], [0.5, 0.5, -2], [1.0, -0.5, -2]], np.float32)  # fmt: skip
    triangles = np.array([[0, 1, 2], [3, 4, 5]], np.int32)
    w2c = np.eye(4, dtype=np.float32)[None]
    intr = np.array([[40, 40, 32, 24]], np.float32)
    two_sided, vis, (pos, tri) = rasterize(device, positions, triangles, w2c, intr, 64, 48)
    culled, _, _ = rasterize(device, positions, triangles, w2c, intr, 64, 48, cull=True)
    ids = two_sided["triangle"][0]
    assert (ids == 0).sum() > 50 and (ids == 1).sum() > 50
    assert np.array_equal(culled["triangle"][0] == 0, ids == 0) and not (culled["triangle"][0] == 1).any()
    # corner normals pointing away from the camera are flipped towards it
    normals = np.tile(np.array([0, 0, -1], np.float32), (6, 1))
    gb = gbuffer(vis, pos, tri, wp.zeros(6, dtype=wp.vec2, device=device),
                 wp.array(normals, dtype=wp.vec3, device=device), wp.array([3, 5], dtype=wp.int32, device=device),
                 wp.zeros(2, dtype=wp.int32, device=device), wp.zeros(1, dtype=wp.vec3, device=device),
                 w2c, intr)  # fmt: skip
    n = gb.normal.numpy().reshape(48, 64, 3)
    mat = gb.material.numpy().reshape(48, 64)
    assert np.allclose(n[ids >= 0], [0, 0, 1]) and (mat[ids == 1] == 5).all() and (mat[ids < 0] == -1).all()


def test_gbuffer_tangents_match_reference(device, rng):
    """Tangent frames (only built when corner tangents are given): interpolated, orthogonal to the
    shading normal, flipped with it on back faces; w = 0 where a triangle has no uv or no tangent."""
    positions, triangles, w2c, intr = random_scene(rng)
    num_triangles = len(triangles)
    corner_uvs = rng.uniform(0.0, 1.0, (num_triangles, 3, 2)).astype(np.float32)
    normals = rng.normal(size=(num_triangles, 3, 3))
    normals = (normals / np.linalg.norm(normals, axis=-1, keepdims=True)).astype(np.float32)
    tangents = rng.normal(size=(num_triangles, 3, 4))
    tangents[..., 3] = np.where(rng.uniform(size=(num_triangles, 1)) < 0.5, -1.0, 1.0)
    tangents[rng.uniform(size=num_triangles) < 0.15] = 0.0  # triangles without a normal map
    tangents = tangents.astype(np.float32)
    has_uv = rng.uniform(size=num_triangles) < 0.85
    material_ids = np.zeros(num_triangles, np.int32)
    centers = np.linalg.inv(w2c.astype(np.float64))[:, :3, 3].astype(np.float32)
    got, vis, (pos, tri) = rasterize(device, positions, triangles, w2c, intr, 64, 48, 0.5)
    arrays = [wp.array(corner_uvs.reshape(-1, 2), dtype=wp.vec2, device=device),
              wp.array(normals.reshape(-1, 3), dtype=wp.vec3, device=device),
              wp.array(material_ids, dtype=wp.int32, device=device),
              wp.array(has_uv.astype(np.int32), dtype=wp.int32, device=device),
              wp.array(centers, dtype=wp.vec3, device=device), w2c, intr]
    plain = gbuffer(vis, pos, tri, *arrays)
    assert plain.tangent is None
    gb = gbuffer(vis, pos, tri, *arrays, corner_tangents=wp.array(tangents.reshape(-1, 4), dtype=wp.vec4, device=device))
    want = ref.gbuffer(got["triangle"], got["barycentric"].astype(np.float64), got["depth"], positions, triangles,
                       corner_uvs, normals, material_ids, has_uv, centers, w2c, intr, corner_tangents=tangents)
    shape = got["triangle"].shape
    tangent = gb.tangent.numpy().reshape(*shape, 4)
    np.testing.assert_allclose(tangent, want["tangent"], atol=1e-4)
    np.testing.assert_array_equal(gb.normal.numpy(), plain.normal.numpy())  # nothing else changes
    framed = tangent[..., 3] != 0
    assert framed.sum() > 100 and (tangent[..., 3] == 0).sum() > 10
    n = gb.normal.numpy().reshape(*shape, 3)
    np.testing.assert_allclose(np.sum(n[framed] * tangent[framed][:, :3], axis=1), 0.0, atol=1e-5)
    assert set(np.unique(tangent[framed][:, 3])) == {-1.0, 1.0}
