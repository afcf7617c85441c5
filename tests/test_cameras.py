"""Cameras: projection convention, generators' framing, OpenCV conversion, transforms.json I/O."""
import json
import math

import numpy as np
import pytest
from PIL import Image

from warptex.cameras import (
    Cameras, cameras_from_opencv, fibonacci_cameras, load_cameras, look_at, orbit_cameras,
    random_cameras, save_cameras, to_opencv,
)
from warptex.errors import WarptexError


def translation(x, y, z):
    m = np.eye(4, dtype=np.float32)
    m[:3, 3] = (x, y, z)
    return m


def sphere_points(center, radius, count=2000):
    i = np.arange(count) + 0.5
    y = 1 - 2 * i / count
    ring = np.sqrt(1 - y * y)
    angle = i * math.pi * (3 - math.sqrt(5))
    return np.asarray(center) + radius * np.stack([ring * np.cos(angle), y, ring * np.sin(angle)], 1)


def random_batch(rng, views=5, width=64, height=48):
    c2w = look_at(rng.normal(size=(views, 3)) * 4 + [0, 0, 6], rng.normal(size=3) * 0.1)
    return Cameras(c2w, rng.uniform(40, 80, views), rng.uniform(40, 80, views),
                   rng.uniform(28, 36, views), rng.uniform(20, 28, views), width, height)


# ---------------------------------------------------------------- projection convention


def test_known_point_lands_on_hand_computed_pixel():
    cameras = Cameras(translation(0, 0, 5), 100.0, 100.0, 64.0, 48.0, 128, 96)
    pixels, depth = cameras.project(np.array([[1.0, 0.5, 0.0], [0.0, 0.0, 0.0]]))
    # (1, 0.5, 0) is (1, 0.5, -5) in camera space: px = 64 + 100 * 1/5, py = 48 - 100 * 0.5/5.
    np.testing.assert_allclose(pixels[0], [[84.0, 38.0], [64.0, 48.0]], atol=1e-5)
    np.testing.assert_allclose(depth[0], [5.0, 5.0], atol=1e-6)


def test_rotated_camera_hand_computed():
    # At (3, 0, 0) looking at the origin: camera -z is world -x, so camera +x is world -z.
    c2w = look_at([[3.0, 0.0, 0.0]], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(c2w[0, :3, 0], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(c2w[0, :3, 1], [0, 1, 0], atol=1e-6)
    cameras = Cameras(c2w, 60.0, 50.0, 32.0, 24.0, 64, 48)
    pixels, depth = cameras.project(np.array([[0.0, 0.0, -1.0], [0.0, 1.5, 0.0]]))
    np.testing.assert_allclose(pixels[0], [[32 + 60 / 3, 24], [32, 24 - 50 * 1.5 / 3]], atol=1e-5)
    np.testing.assert_allclose(depth[0], [3.0, 3.0], atol=1e-6)


def test_points_behind_camera_have_nan_pixels():
    cameras = Cameras(translation(0, 0, 5), 100.0, 100.0, 64.0, 48.0, 128, 96)
    pixels, depth = cameras.project(np.array([[0.0, 0.0, 6.0]]))
    assert depth[0, 0] == pytest.approx(-1.0)
    assert np.all(np.isnan(pixels[0, 0]))


def test_projection_matrices_agree_with_project(rng):
    cameras = random_batch(rng)
    points = rng.normal(size=(50, 3))
    pixels, depth = cameras.project(points)
    clip = np.einsum("vij,nj->vni", cameras.view_projection().astype(np.float64),
                     np.concatenate([points, np.ones((50, 1))], 1))
    ndc = clip[..., :3] / clip[..., 3:]
    np.testing.assert_allclose(clip[..., 3], depth, rtol=1e-4)
    np.testing.assert_allclose((ndc[..., 0] + 1) / 2 * cameras.width, pixels[..., 0], atol=1e-3)
    np.testing.assert_allclose((1 - ndc[..., 1]) / 2 * cameras.height, pixels[..., 1], atol=1e-3)
    near_far = Cameras(translation(0, 0, 0), 1.0, 1.0, 0.5, 0.5, 1, 1, near=0.5, far=20.0)
    z = near_far.projection_matrices()[0].astype(np.float64) @ np.array([[0, 0, -0.5, 1], [0, 0, -20, 1]]).T
    np.testing.assert_allclose(z[2] / z[3], [-1.0, 1.0], atol=1e-5)


def test_helpers_and_indexing(rng):
    cameras = random_batch(rng, views=6)
    assert len(cameras) == 6
    assert cameras.intrinsics().shape == (6, 4) and cameras.intrinsics().dtype == np.float32
    np.testing.assert_allclose(cameras.intrinsics()[:, 2], cameras.cx)
    np.testing.assert_allclose(cameras.world_to_camera() @ cameras.camera_to_world, np.tile(np.eye(4), (6, 1, 1)), atol=1e-5)
    np.testing.assert_allclose(cameras.centers(), cameras.camera_to_world[:, :3, 3])
    one = cameras[2]
    assert len(one) == 1 and one.fx[0] == cameras.fx[2]
    assert len(cameras[-1]) == 1 and cameras[-1].cy[0] == cameras.cy[5]
    assert len(cameras[1:4]) == 3
    picked = cameras[np.array([5, 0])]
    np.testing.assert_array_equal(picked.camera_to_world, cameras.camera_to_world[[5, 0]])
    mask = np.zeros(6, bool)
    mask[[1, 3]] = True
    assert len(cameras[mask]) == 2
    with pytest.raises(IndexError):
        cameras[6]
    assert {cameras: 1}[cameras] == 1  # hashable by identity, for per-object caches


def test_scaled_keeps_the_image_content(rng):
    cameras = random_batch(rng)
    points = rng.normal(size=(20, 3))
    double = cameras.scaled(2)
    assert (double.width, double.height) == (128, 96)
    np.testing.assert_allclose(double.project(points)[0], 2 * cameras.project(points)[0], rtol=1e-5, atol=1e-3)
    half = cameras.scaled(0.5)
    assert (half.width, half.height) == (32, 24)


def test_reframed_moves_content_by_a_similarity_about_the_principal_point(rng):
    """A point at pixel x lands at c + shift + zoom R(roll) (x - c) (y down, roll clockwise on
    screen), and image_map is that affine map, with pixel centres at integers."""
    cameras = random_batch(rng)
    cameras.fy[:] = cameras.fx  # the similarity is a rotation on screen for square pixels
    V = len(cameras)
    shift, zoom, roll = rng.normal(size=(V, 2)), 1 + 0.05 * rng.normal(size=V), 0.1 * rng.normal(size=V)
    moved = cameras.reframed(shift, zoom, roll)
    np.testing.assert_allclose(moved.centers(), cameras.centers(), atol=1e-6)
    points = rng.normal(size=(40, 3))
    before, after = cameras.project(points)[0].astype(np.float64), moved.project(points)[0].astype(np.float64)
    c = np.stack([cameras.cx, cameras.cy], 1)[:, None].astype(np.float64)
    turn = np.stack([np.stack([np.cos(roll), -np.sin(roll)], -1), np.stack([np.sin(roll), np.cos(roll)], -1)], 1)
    expected = c + shift[:, None] + zoom[:, None, None] * np.einsum("vij,vnj->vni", turn, before - c)
    np.testing.assert_allclose(after, expected, atol=2e-3)
    m = cameras.image_map(moved)
    mapped = np.einsum("vij,vnj->vni", m[:, :, :2], before - 0.5) + m[:, None, :, 2] + 0.5
    np.testing.assert_allclose(mapped, after, atol=2e-3)
    np.testing.assert_allclose(cameras.image_map(cameras), np.broadcast_to(np.eye(2, 3), (V, 2, 3)), atol=1e-9)
    with pytest.raises(WarptexError, match="zoom"):
        cameras.reframed(zoom=0.0)


@pytest.mark.parametrize("change, message", [
    (dict(camera_to_world=np.zeros((2, 3, 4))), "shape"),
    (dict(camera_to_world=np.full((1, 4, 4), np.nan)), "NaN"),
    (dict(fx=-1.0), "positive"),
    (dict(fy=np.array([1.0, 2.0])), "shape"),
    (dict(cx=np.inf), "NaN or infinite"),
    (dict(width=0), "width"),
    (dict(height=10.5), "height"),
    (dict(near=2.0, far=1.0), "near"),
])
def test_invalid_cameras_raise(change, message):
    args = dict(camera_to_world=np.eye(4)[None], fx=1.0, fy=1.0, cx=0.5, cy=0.5, width=1, height=1)
    args.update(change)
    with pytest.raises(WarptexError, match=message):
        Cameras(**args)


# ---------------------------------------------------------------- generators


GENERATORS = {
    "orbit": lambda c, r, w, h: orbit_cameras(c, r, azimuths=6, width=w, height=h),
    "fibonacci": lambda c, r, w, h: fibonacci_cameras(c, r, 25, width=w, height=h),
    "random": lambda c, r, w, h: random_cameras(c, r, 25, width=w, height=h, seed=3),
}


@pytest.mark.parametrize("name", GENERATORS)
@pytest.mark.parametrize("width, height", [(64, 64), (160, 90)])
def test_generators_center_and_fit_the_sphere(name, width, height):
    center, radius = np.array([0.3, -1.0, 2.0]), 1.7
    cameras = GENERATORS[name](center, radius, width, height)
    distance = radius / math.sin(math.radians(20)) * 1.1
    np.testing.assert_allclose(np.linalg.norm(cameras.centers() - center, axis=1), distance, rtol=1e-5)
    to_center = (center - cameras.centers()) / distance
    np.testing.assert_allclose(cameras.view_directions(), to_center, atol=1e-5)
    pixels, depth = cameras.project(center[None])
    np.testing.assert_allclose(pixels[:, 0], np.tile([width / 2, height / 2], (len(cameras), 1)), atol=1e-3)
    pixels, depth = cameras.project(sphere_points(center, radius))
    assert np.all(depth > cameras.near) and np.all(depth < cameras.far)
    assert np.all((pixels >= 0) & (pixels <= [width, height]))
    # Auto-framing is tight: the sphere spans most of the shorter side, not a speck in the middle.
    extent = np.abs(pixels - [width / 2, height / 2]).max(axis=(1, 2))
    assert np.all(extent > 0.8 * min(width, height) / 2)
    rotation = cameras.camera_to_world[:, :3, :3].astype(np.float64)
    np.testing.assert_allclose(rotation.transpose(0, 2, 1) @ rotation, np.tile(np.eye(3), (len(cameras), 1, 1)), atol=1e-5)
    assert np.all(np.linalg.det(rotation) > 0)
    np.testing.assert_allclose(rotation[:, 1, 0], 0, atol=1e-5)  # no roll: image x stays horizontal
    assert np.all(rotation[:, 1, 1] >= -1e-6)  # image up points to world +y's side


def test_orbit_layout_and_poles():
    cameras = orbit_cameras([0, 0, 0], 1.0, elevations_deg=(0, 90, -90), azimuths=[0, 90])
    assert len(cameras) == 6
    d = cameras.centers() / np.linalg.norm(cameras.centers(), axis=1, keepdims=True)
    np.testing.assert_allclose(d[0], [0, 0, 1], atol=1e-6)  # azimuth 0 on +z
    np.testing.assert_allclose(d[1], [1, 0, 0], atol=1e-6)  # azimuth 90 on +x
    np.testing.assert_allclose(d[2:4], [[0, 1, 0]] * 2, atol=1e-6)
    np.testing.assert_allclose(d[4:], [[0, -1, 0]] * 2, atol=1e-6)
    assert np.all(np.isfinite(cameras.camera_to_world))
    pixels, _ = cameras.project(np.zeros((1, 3)))
    np.testing.assert_allclose(pixels[:, 0], 256, atol=1e-3)
    # Looking down from the pole, image up is world -z, the limit of views approaching from +z.
    np.testing.assert_allclose(cameras.camera_to_world[2, :3, 1], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(cameras.camera_to_world[4, :3, 1], [0, 0, 1], atol=1e-6)
    near_pole = orbit_cameras([0, 0, 0], 1.0, elevations_deg=(89.99,), azimuths=[0])
    np.testing.assert_allclose(near_pole.camera_to_world[0, :3, 1], [0, 0, -1], atol=1e-3)


def test_fibonacci_is_uniform_and_random_is_seeded():
    directions = fibonacci_cameras([0, 0, 0], 1.0, 400).centers()
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    assert np.linalg.norm(directions.mean(0)) < 0.02
    np.testing.assert_allclose(np.mean(directions ** 2, axis=0), 1 / 3, atol=0.02)
    a = random_cameras([0, 0, 0], 1.0, 10, seed=7)
    b = random_cameras([0, 0, 0], 1.0, 10, seed=7)
    c = random_cameras([0, 0, 0], 1.0, 10, seed=8)
    np.testing.assert_array_equal(a.camera_to_world, b.camera_to_world)
    assert not np.allclose(a.camera_to_world, c.camera_to_world)
    band = random_cameras([0, 0, 0], 1.0, 200, elevation_range_deg=(10, 40)).centers()
    elevation = np.degrees(np.arcsin(band[:, 1] / np.linalg.norm(band, axis=1)))
    assert elevation.min() >= 10 - 1e-3 and elevation.max() <= 40 + 1e-3


def test_generator_bad_inputs():
    with pytest.raises(WarptexError, match="radius"):
        orbit_cameras([0, 0, 0], 0.0)
    with pytest.raises(WarptexError, match="center"):
        fibonacci_cameras([0, 0], 1.0, 4)
    with pytest.raises(WarptexError, match="count"):
        random_cameras([0, 0, 0], 1.0, 0)


# ---------------------------------------------------------------- OpenCV


def opencv_project(w2c, K, points):
    camera = np.einsum("vij,nj->vni", w2c[:, :3, :3].astype(np.float64), points) + w2c[:, None, :3, 3]
    uv = camera[..., :2] / camera[..., 2:]
    return np.stack([K[:, None, 0, 0] * uv[..., 0] + K[:, None, 0, 2],
                     K[:, None, 1, 1] * uv[..., 1] + K[:, None, 1, 2]], -1)


def test_opencv_round_trip_same_pixels(rng):
    cameras = random_batch(rng, views=4)
    points = rng.normal(size=(100, 3))
    pixels, _ = cameras.project(points)
    w2c, K = to_opencv(cameras)
    # OpenCV puts pixel centres at integers, warptex at +0.5.
    np.testing.assert_allclose(opencv_project(w2c, K, points) + 0.5, pixels, atol=2e-3)
    back = cameras_from_opencv(w2c, K, cameras.width, cameras.height)
    np.testing.assert_allclose(back.camera_to_world, cameras.camera_to_world, atol=1e-5)
    np.testing.assert_allclose(back.intrinsics(), cameras.intrinsics(), atol=1e-4)
    np.testing.assert_allclose(back.project(points)[0], pixels, atol=2e-3)
    w2c_corner, K_corner = to_opencv(cameras, opencv_pixel_centers=False)
    np.testing.assert_allclose(opencv_project(w2c_corner, K_corner, points), pixels, atol=2e-3)
    pair = cameras_from_opencv((w2c[:, :3, :3], w2c[:, :3, 3]), K[0], cameras.width, cameras.height)
    np.testing.assert_allclose(pair.camera_to_world, cameras.camera_to_world, atol=1e-5)


def test_opencv_identity_is_flipped_opengl():
    K = np.array([[100.0, 0, 31.5], [0, 100.0, 23.5], [0, 0, 1]])
    cameras = cameras_from_opencv(np.eye(4), K, 64, 48)
    np.testing.assert_allclose(cameras.camera_to_world[0], np.diag([1, -1, -1, 1]), atol=1e-7)
    pixels, depth = cameras.project(np.array([[0.0, 0.0, 5.0], [0.5, 0.25, 5.0]]))
    np.testing.assert_allclose(pixels[0], [[32, 24], [42, 29]], atol=1e-5)  # +x right, +y down
    assert depth[0, 0] == pytest.approx(5.0)
    with pytest.raises(WarptexError, match="skew"):
        cameras_from_opencv(np.eye(4), K + np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0]]), 64, 48)


# ---------------------------------------------------------------- transforms.json


def test_save_load_round_trip_global_intrinsics(tmp_path, rng):
    cameras = Cameras(random_batch(rng).camera_to_world, 50.0, 52.0, 31.0, 25.0, 64, 48, near=0.1, far=50.0)
    target = tmp_path / "out" / "transforms.json"
    save_cameras(target, cameras, extra={"aabb_scale": 4})
    meta = json.loads(target.read_text())
    assert meta["fl_x"] == 50.0 and meta["w"] == 64 and meta["aabb_scale"] == 4
    assert "fl_x" not in meta["frames"][0]
    assert [p.name for p in target.parent.iterdir()] == ["transforms.json"]  # no temp file left
    loaded, frames = load_cameras(target.parent)  # a folder means its transforms.json
    np.testing.assert_array_equal(loaded.camera_to_world, cameras.camera_to_world)
    np.testing.assert_array_equal(loaded.intrinsics(), cameras.intrinsics())
    assert (loaded.width, loaded.height, loaded.near, loaded.far) == (64, 48, 0.1, 50.0)
    assert frames[0]["file_path"] == "frame_00000.png" and frames[0]["image_path"] is None


def test_save_load_round_trip_per_frame_intrinsics(tmp_path, rng):
    cameras = random_batch(rng, views=3)
    cameras.fy[:] = 60.0
    save_cameras(tmp_path / "t.json", cameras, file_paths=["a.png", "b.png", "c.png"],
                 frame_extra=[{"mask_path": f"m{i}.png"} for i in range(3)])
    meta = json.loads((tmp_path / "t.json").read_text())
    assert "fl_x" not in meta and meta["fl_y"] == 60.0
    assert all("fl_x" in f and "cx" in f and "fl_y" not in f for f in meta["frames"])
    (tmp_path / "b.png").write_bytes(b"")  # existence is all that resolution checks
    (tmp_path / "m1.png").write_bytes(b"")
    loaded, frames = load_cameras(tmp_path / "t.json")
    np.testing.assert_array_equal(loaded.intrinsics(), cameras.intrinsics())
    assert [f["image_path"] for f in frames] == [None, str((tmp_path / "b.png").resolve()), None]
    assert frames[1]["mask_path"] == str((tmp_path / "m1.png").resolve())


def write_json(folder, meta):
    path = folder / "transforms.json"
    path.write_text(json.dumps(meta))
    return path


def test_camera_angle_and_extensionless_paths(tmp_path):
    (tmp_path / "train").mkdir()
    (tmp_path / "masks").mkdir()
    Image.new("RGB", (40, 30)).save(tmp_path / "train" / "r_0.png")
    Image.new("RGB", (40, 30)).save(tmp_path / "train" / "r_1.jpg")
    Image.new("L", (40, 30)).save(tmp_path / "masks" / "r_0.png")
    c2w = np.eye(4).tolist()
    path = write_json(tmp_path, {"camera_angle_x": 0.8, "frames": [
        {"file_path": "./train/r_0", "mask_path": "masks/r_0", "transform_matrix": c2w},
        {"file_path": "./train/r_1", "transform_matrix": c2w},
    ]})
    cameras, frames = load_cameras(path)
    assert (cameras.width, cameras.height) == (40, 30)  # from the first image
    focal = 0.5 * 40 / math.tan(0.4)
    np.testing.assert_allclose(cameras.fx, focal, rtol=1e-6)
    np.testing.assert_allclose(cameras.fy, focal, rtol=1e-6)
    np.testing.assert_allclose(cameras.cx, 20) and np.testing.assert_allclose(cameras.cy, 15)
    assert frames[0]["image_path"] == str((tmp_path / "train" / "r_0.png").resolve())
    assert frames[1]["image_path"] == str((tmp_path / "train" / "r_1.jpg").resolve())
    assert frames[0]["mask_path"] == str((tmp_path / "masks" / "r_0.png").resolve())
    assert frames[1]["mask_path"] is None

    path = write_json(tmp_path, {"camera_angle_x": 0.8, "camera_angle_y": 0.5, "w": 80, "h": 60,
                                 "frames": [{"file_path": "x", "transform_matrix": c2w}]})
    cameras, _ = load_cameras(path)
    np.testing.assert_allclose(cameras.fy, 0.5 * 60 / math.tan(0.25), rtol=1e-6)


def test_exr_size_is_read_from_header(tmp_path):
    import OpenEXR

    pixels = np.zeros((6, 9, 3), np.float32)
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"RGB": pixels}).write(str(tmp_path / "f.exr"))
    path = write_json(tmp_path, {"fl_x": 10, "frames": [{"file_path": "f", "transform_matrix": np.eye(4).tolist()}]})
    cameras, _ = load_cameras(path)
    assert (cameras.width, cameras.height) == (9, 6)


GOOD_FRAME = {"file_path": "a.png", "transform_matrix": np.eye(4).tolist()}


@pytest.mark.parametrize("content, message", [
    ("{not json", "not valid JSON"),
    (json.dumps({"fl_x": 1, "w": 4, "h": 4, "frames": []}), "no frames"),
    (json.dumps({"fl_x": 1, "w": 4, "h": 4}), "no frames"),
    (json.dumps([1, 2]), "JSON object"),
    (json.dumps({"fl_x": 1, "w": 4, "h": 4, "frames": [{"file_path": "a.png"}]}), "transform_matrix"),
    (json.dumps({"fl_x": 1, "w": 4, "h": 4, "frames": [{"file_path": "a", "transform_matrix": [[1, 2]]}]}), "4x4"),
    ('{"fl_x": 1, "w": 4, "h": 4, "frames": [{"transform_matrix": [[NaN,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]}', "NaN"),
    (json.dumps({"w": 4, "h": 4, "frames": [GOOD_FRAME]}), "focal"),
    (json.dumps({"fl_x": 1, "frames": [GOOD_FRAME]}), "w and h are missing"),
    (json.dumps({"fl_x": "big", "w": 4, "h": 4, "frames": [GOOD_FRAME]}), "number"),
    (json.dumps({"fl_x": 1, "w": 4, "h": 4, "frames": [GOOD_FRAME, dict(GOOD_FRAME, file_path="b.png", w=8)]}),
     "'b.png'.*8x4.*one resolution"),
    (json.dumps({"camera_model": "OPENCV_FISHEYE", "fl_x": 1, "w": 4, "h": 4, "frames": [GOOD_FRAME]}), "pinhole"),
])
def test_bad_transforms_name_the_file(tmp_path, content, message):
    path = tmp_path / "bad_transforms.json"
    path.write_text(content)
    with pytest.raises(WarptexError, match=message) as info:
        load_cameras(path)
    assert "bad_transforms.json" in str(info.value) and info.value.path == str(path)


def test_missing_file_names_the_file(tmp_path):
    with pytest.raises(WarptexError, match="cannot read") as info:
        load_cameras(tmp_path / "nowhere.json")
    assert "nowhere.json" in str(info.value)


def test_save_overwrites_atomically_and_checks_lengths(tmp_path, rng):
    cameras = random_batch(rng, views=2)
    target = tmp_path / "transforms.json"
    target.write_text("old")
    save_cameras(target, cameras)
    assert len(load_cameras(target)[0]) == 2
    with pytest.raises(WarptexError, match="file_paths"):
        save_cameras(target, cameras, file_paths=["only_one.png"])
    assert len(load_cameras(target)[0]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["transforms.json"]
