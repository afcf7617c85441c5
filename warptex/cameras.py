"""Pinhole camera batches (the `Cameras` contract of docs/architecture.md), their transforms.json and
OpenCV conversions, and generators of views around a bounding sphere."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from warptex.errors import WarptexError
from warptex.limits import check_image_size

# Tried in this order when a frame's file_path has no extension (NeRF-synthetic writes "./train/r_0").
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".exr")
# OpenGL camera axes are OpenCV's with y and z negated; the same matrix converts both ways.
_FLIP_YZ = np.diag([1.0, -1.0, -1.0, 1.0])
_INTRINSIC_KEYS = ("fl_x", "fl_y", "cx", "cy")
# Projection models that are not a pinhole: warptex has no way to render them.
_UNSUPPORTED_MODELS = ("OPENCV_FISHEYE", "FISHEYE", "EQUIRECTANGULAR", "SPHERICAL")


@dataclass(eq=False)  # identity equality keeps Cameras hashable, so engines can cache per object
class Cameras:
    """A batch of V pinhole cameras sharing one resolution.

    Camera space uses OpenGL axes (x right, y up, looking along -z). A camera-space point
    (xc, yc, zc) with zc < 0 lands on pixel coordinates `px = cx + fx * xc / depth`,
    `py = cy - fy * yc / depth` with `depth = -zc`, measured from the image's top-left corner
    (pixel (x, y) covers [x, x+1) x [y, y+1), its centre is at (x+0.5, y+0.5)).
    Scalars given for fx, fy, cx, cy are broadcast to every view.
    """

    camera_to_world: np.ndarray  # [V,4,4] float32
    fx: np.ndarray  # [V] float32, pixels
    fy: np.ndarray  # [V] float32, pixels
    cx: np.ndarray  # [V] float32, pixels from the left edge
    cy: np.ndarray  # [V] float32, pixels from the top edge
    width: int
    height: int
    near: float = 0.01
    far: float = 1000.0

    def __post_init__(self):
        matrices = np.asarray(self.camera_to_world, dtype=np.float64)
        if matrices.shape == (4, 4):
            matrices = matrices[None]
        if matrices.ndim != 3 or matrices.shape[1:] != (4, 4) or len(matrices) == 0:
            raise WarptexError(f"camera_to_world must have shape [V,4,4] with V >= 1, got {matrices.shape}")
        if not np.all(np.isfinite(matrices)):
            raise WarptexError("camera_to_world contains NaN or infinite values")
        if not np.allclose(matrices[:, 3], [0.0, 0.0, 0.0, 1.0], atol=1e-4):
            raise WarptexError("camera_to_world must be affine: its last row must be [0, 0, 0, 1]")
        if np.any(np.abs(np.linalg.det(matrices[:, :3, :3])) < 1e-12):
            raise WarptexError("camera_to_world has a singular rotation part")
        views = len(matrices)
        self.camera_to_world = np.ascontiguousarray(matrices, dtype=np.float32)
        for name in ("fx", "fy", "cx", "cy"):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            if values.ndim == 0:
                values = np.full(views, float(values))
            if values.shape != (views,):
                raise WarptexError(f"{name} must be a scalar or have shape [{views}], got {values.shape}")
            if not np.all(np.isfinite(values)):
                raise WarptexError(f"{name} contains NaN or infinite values")
            if name in ("fx", "fy") and np.any(values <= 0):
                raise WarptexError(f"focal length {name} must be positive, got {values.min():g}")
            setattr(self, name, np.ascontiguousarray(values, dtype=np.float32))
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not float(value).is_integer() or int(value) <= 0:
                raise WarptexError(f"{name} must be a positive integer, got {value!r}")
            setattr(self, name, int(value))
        self.near, self.far = float(self.near), float(self.far)
        if not (0.0 < self.near < self.far < math.inf):
            raise WarptexError(f"need 0 < near < far < inf, got near={self.near:g} far={self.far:g}")

    def __len__(self) -> int:
        return len(self.camera_to_world)

    def __getitem__(self, index) -> Cameras:
        """Subset of the views (int, slice, integer index array or boolean mask); always a batch."""
        if isinstance(index, (int, np.integer)):
            if not -len(self) <= index < len(self):
                raise IndexError(f"camera index {index} out of range for {len(self)} views")
            index = [int(index)]
        elif not isinstance(index, slice):
            index = np.asarray(index)
            if index.dtype != bool and not np.issubdtype(index.dtype, np.integer):
                raise IndexError(f"cameras can be indexed by int, slice or index array, not {index.dtype}")
        return Cameras(
            self.camera_to_world[index], self.fx[index], self.fy[index], self.cx[index], self.cy[index],
            self.width, self.height, self.near, self.far,
        )

    def __repr__(self) -> str:
        return f"Cameras(views={len(self)}, width={self.width}, height={self.height}, near={self.near:g}, far={self.far:g})"

    def world_to_camera(self) -> np.ndarray:
        """[V,4,4] float32, the inverse of camera_to_world."""
        return np.linalg.inv(self.camera_to_world.astype(np.float64)).astype(np.float32)

    def centers(self) -> np.ndarray:
        """[V,3] float32 camera positions in world space."""
        return self.camera_to_world[:, :3, 3].copy()

    def view_directions(self) -> np.ndarray:
        """[V,3] float32 unit world-space directions the cameras look along (their -z axis)."""
        forward = -self.camera_to_world[:, :3, 2].astype(np.float64)
        return (forward / np.linalg.norm(forward, axis=1, keepdims=True)).astype(np.float32)

    def intrinsics(self) -> np.ndarray:
        """[V,4] float32 rows (fx, fy, cx, cy)."""
        return np.stack([self.fx, self.fy, self.cx, self.cy], axis=1)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points [N,3] -> (pixel coordinates [V,N,2] float32, depth -zc [V,N] float32).

        Pixels of points at or behind a camera's plane (depth <= 0) are NaN.
        """
        points = np.asarray(points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3:
            raise WarptexError(f"points must have shape [N,3], got {points.shape}")
        w2c = np.linalg.inv(self.camera_to_world.astype(np.float64))
        camera = np.einsum("vij,nj->vni", w2c[:, :3, :3], points) + w2c[:, None, :3, 3]
        depth = -camera[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse_depth = np.where(depth > 0, 1.0 / depth, np.nan)
        px = self.cx[:, None] + self.fx[:, None] * camera[..., 0] * inverse_depth
        py = self.cy[:, None] - self.fy[:, None] * camera[..., 1] * inverse_depth
        return np.stack([px, py], axis=-1).astype(np.float32), depth.astype(np.float32)

    def projection_matrices(self) -> np.ndarray:
        """[V,4,4] float32 OpenGL clip matrices matching `project` (NDC y up, z in [-1,1] over near..far).

        NDC maps to pixels as `px = (x_ndc + 1) / 2 * width`, `py = (1 - y_ndc) / 2 * height`.
        """
        n, f = self.near, self.far
        out = np.zeros((len(self), 4, 4), np.float64)
        out[:, 0, 0] = 2.0 * self.fx / self.width
        out[:, 0, 2] = 1.0 - 2.0 * self.cx / self.width
        out[:, 1, 1] = 2.0 * self.fy / self.height
        out[:, 1, 2] = 2.0 * self.cy / self.height - 1.0
        out[:, 2, 2] = -(f + n) / (f - n)
        out[:, 2, 3] = -2.0 * f * n / (f - n)
        out[:, 3, 2] = -1.0
        return out.astype(np.float32)

    def view_projection(self) -> np.ndarray:
        """[V,4,4] float32 world -> clip matrices, `projection_matrices() @ world_to_camera()`."""
        w2c = np.linalg.inv(self.camera_to_world.astype(np.float64))
        return (self.projection_matrices().astype(np.float64) @ w2c).astype(np.float32)

    def shifted(self, shift) -> Cameras:
        """Same views with each principal point moved by `shift` [V,2] pixels (x right, y down):
        every view's image content moves by exactly that, with no resampling."""
        shift = np.asarray(shift, np.float64)
        return Cameras(self.camera_to_world.copy(), self.fx, self.fy, self.cx + shift[:, 0], self.cy + shift[:, 1],
                       self.width, self.height, self.near, self.far)

    def reframed(self, shift=None, zoom=None, roll=None) -> Cameras:
        """Same camera centres, each view's image moved by a similarity about its principal
        point: content at pixel x lands at c + shift + zoom * R(roll) (x - c) (for fx = fy; c the
        principal point). `shift` [V,2] pixels moves the principal point, `zoom` [V] multiplies
        both focal lengths, `roll` [V] radians turns the camera about its viewing axis (positive
        turns the content clockwise on screen, y down). No resampling: a render through the
        result is the view reframed sharp, as a generative model that framed the object a little
        differently draws it."""
        V = len(self)
        shift = np.zeros((V, 2)) if shift is None else np.asarray(shift, np.float64).reshape(V, 2)
        zoom = np.ones(V) if zoom is None else np.broadcast_to(np.asarray(zoom, np.float64), (V,))
        roll = np.zeros(V) if roll is None else np.broadcast_to(np.asarray(roll, np.float64), (V,))
        if not (np.all(np.isfinite(zoom)) and np.all(zoom > 0)):
            raise WarptexError(f"zoom must be positive and finite, got {zoom.min():g}")
        turn = np.repeat(np.eye(4)[None], V, 0)
        # The camera turned by +roll about its z axis (counter-clockwise, y up in camera space)
        # sees the content turned the other way: clockwise on screen, where y points down.
        c, s = np.cos(roll), np.sin(roll)
        turn[:, 0, 0], turn[:, 0, 1], turn[:, 1, 0], turn[:, 1, 1] = c, -s, s, c
        matrices = self.camera_to_world.astype(np.float64) @ turn
        return Cameras(matrices, self.fx * zoom, self.fy * zoom, self.cx + shift[:, 0], self.cy + shift[:, 1],
                       self.width, self.height, self.near, self.far)

    def image_map(self, other: Cameras) -> np.ndarray:
        """[V,2,3] float64: where content at pixel index x (pixel centres at integers) under these
        cameras lands under `other`, x' = A x + b, exact when the two share camera centres (the
        cameras differ by intrinsics and a rotation, as `reframed` makes them)."""
        if len(other) != len(self):
            raise WarptexError(f"image_map needs as many views: {len(self)} against {len(other)}")
        corners = np.array([[0.0, 0.0], [self.width, 0.0], [0.0, self.height]])
        # Rays through the three pixels in this camera's space, then in the other's.
        rays = np.stack([(corners[None, :, 0] + 0.5 - self.cx[:, None].astype(np.float64)) / self.fx[:, None],
                         -(corners[None, :, 1] + 0.5 - self.cy[:, None].astype(np.float64)) / self.fy[:, None],
                         -np.ones((len(self), 3))], axis=-1)
        relative = np.linalg.inv(other.camera_to_world[:, :3, :3].astype(np.float64)) @ \
            self.camera_to_world[:, :3, :3].astype(np.float64)
        seen = np.einsum("vij,vnj->vni", relative, rays)
        depth = -seen[..., 2]
        px = other.cx[:, None] + other.fx[:, None] * seen[..., 0] / depth - 0.5
        py = other.cy[:, None] - other.fy[:, None] * seen[..., 1] / depth - 0.5
        # Solve [x y 1] for the three correspondences.
        basis = np.concatenate([corners, np.ones((3, 1))], axis=1)
        solve = np.linalg.inv(basis)
        return np.stack([solve @ px[..., None], solve @ py[..., None]], axis=1)[..., 0]

    def scaled(self, factor: float) -> Cameras:
        """Same views at `factor` times the resolution (2 for 2x2 supersampling).

        The resolution is rounded to whole pixels and the intrinsics scaled by the exact per-axis
        ratio, so the image covers the same field of view.
        """
        if not (factor > 0 and math.isfinite(factor)):
            raise WarptexError(f"scale factor must be positive and finite, got {factor!r}")
        width, height = max(1, round(self.width * factor)), max(1, round(self.height * factor))
        sx, sy = width / self.width, height / self.height
        return Cameras(
            self.camera_to_world.copy(), self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy,
            width, height, self.near, self.far,
        )


# ----------------------------------------------------------------------------------------------
# transforms.json (nerfstudio / instant-ngp)


def _resolve_file(folder: Path, name) -> str | None:
    """Absolute path of an existing file `name` (relative to folder), trying IMAGE_EXTENSIONS when
    it has none or the name as written does not exist; None when nothing is found."""
    if not isinstance(name, str) or not name:
        return None
    base = Path(name) if os.path.isabs(name) else folder / name
    candidates = [base] + [Path(str(base) + ext) for ext in IMAGE_EXTENSIONS + tuple(e.upper() for e in IMAGE_EXTENSIONS)]
    for candidate in candidates:
        if candidate.is_file():
            return str(candidate.resolve())
    return None


def _image_size(path: str) -> tuple[int, int]:
    """(width, height) of an image file without decoding its pixels."""
    if path.lower().endswith(".exr"):
        import OpenEXR

        from warptex.imageio import _native_stderr_silenced

        with _native_stderr_silenced():
            lo, hi = OpenEXR.File(path, header_only=True).header()["dataWindow"]
        return int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # the size is checked where it is read
        with Image.open(path) as image:
            return image.size


def read_json(path, what: str = "file"):
    """Parse a JSON file; every way it can fail (unreadable, not UTF-8, not JSON, nested past
    Python's recursion limit, an integer of more digits than Python converts) is a WarptexError."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise WarptexError(f"cannot read {what}: {exc.strerror or exc}", path) from None
    except UnicodeDecodeError as exc:
        raise WarptexError(f"not valid JSON: not UTF-8 text ({exc.reason} at byte {exc.start})", path) from None
    except RecursionError:
        raise WarptexError("not valid JSON: nested too deeply", path) from None
    except ValueError as exc:  # JSONDecodeError, and int() of a number with too many digits
        raise WarptexError(f"not valid JSON: {exc}", path) from None


def _check_rotations(matrices: np.ndarray, path) -> None:
    """Warn about camera-to-world matrices whose 3x3 part is not a rotation: a mirrored one renders
    the image flipped left to right, a sheared or unevenly scaled one distorts it; both are almost
    always a broken export (OpenCV axes written as OpenGL, a scale baked into the pose)."""
    import warnings

    linear = matrices[:, :3, :3]
    det = np.linalg.det(linear)
    mirrored = np.flatnonzero(det < 0)
    if len(mirrored):
        warnings.warn(f"{path}: frame(s) {_first(mirrored)} have a mirrored rotation (determinant < 0): "
                      "their images render flipped", stacklevel=3)
    scale = np.abs(det)[:, None, None] ** (2.0 / 3.0)
    gram = np.einsum("vji,vjk->vik", linear, linear) / scale
    sheared = np.flatnonzero(np.abs(gram - np.eye(3)).max(axis=(1, 2)) > 1e-3)
    if len(sheared):
        warnings.warn(f"{path}: frame(s) {_first(sheared)} have a sheared or unevenly scaled rotation: "
                      "their images render distorted", stacklevel=3)


def _first(indices, count: int = 5) -> str:
    shown = ", ".join(str(int(i)) for i in indices[:count])
    return shown + (f" and {len(indices) - count} more" if len(indices) > count else "")


def load_cameras(path) -> tuple[Cameras, list[dict]]:
    """Read a nerfstudio / instant-ngp transforms.json (or a folder holding one).

    Intrinsics come from the frame, else the top level: `fl_x fl_y cx cy w h`, or `camera_angle_x`
    (and optionally `camera_angle_y`) with `w h`; fl_y defaults to fl_x, cx, cy to the image
    centre; w, h default to the first image's size. Lens distortion coefficients are ignored.
    `transform_matrix` is camera-to-world with OpenGL axes. Optional top-level `near`, `far`.

    Returns the cameras (one per frame, in file order) and the frame dicts, each a copy of the
    file's frame with `image_path` and `mask_path` set to absolute paths of existing files (or None).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "transforms.json"
    meta = read_json(path, "camera file")
    if not isinstance(meta, dict):
        raise WarptexError("expected a JSON object with a 'frames' list at the top level", path)
    raw_frames = meta.get("frames")
    if not isinstance(raw_frames, list) or not raw_frames:
        raise WarptexError("no frames: expected a non-empty 'frames' list", path)
    model = str(meta.get("camera_model", "")).upper()
    if model in _UNSUPPORTED_MODELS:
        raise WarptexError(f"camera_model {meta['camera_model']!r} is not a pinhole camera; warptex renders pinhole views only", path)

    folder = path.parent
    frames = []
    for i, raw in enumerate(raw_frames):
        if not isinstance(raw, dict):
            raise WarptexError(f"frame {i} is not a JSON object", path)
        frame = dict(raw)
        frame["image_path"] = _resolve_file(folder, raw.get("file_path"))
        frame["mask_path"] = _resolve_file(folder, raw.get("mask_path"))
        frames.append(frame)

    def number(frame_index: int, key: str):
        """The frame's value for key, else the global one, else None; must be a finite number."""
        value = frames[frame_index].get(key, meta.get(key))
        if value is None:
            return None
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise WarptexError(f"frame {frame_index}: {key} must be a number, got {value!r}", path) from None
        if not math.isfinite(value):
            raise WarptexError(f"frame {frame_index}: {key} is not finite", path)
        return value

    first_image_size = None
    matrices, intrinsics, sizes = [], [], []
    for i, frame in enumerate(frames):
        width, height = number(i, "w"), number(i, "h")
        if width is None or height is None:
            if first_image_size is None:
                first_image = frames[0]["image_path"]
                if first_image is None:
                    raise WarptexError(
                        "w and h are missing and the first frame's image "
                        f"{frames[0].get('file_path')!r} was not found to take them from", path)
                try:
                    first_image_size = _image_size(first_image)
                except Exception as exc:  # any decoder failure: the user needs the file name
                    raise WarptexError(f"w and h are missing and the first image cannot be read: {exc}", path) from None
            width = float(first_image_size[0]) if width is None else width
            height = float(first_image_size[1]) if height is None else height
        if width <= 0 or height <= 0 or not width.is_integer() or not height.is_integer():
            raise WarptexError(f"frame {i}: w, h must be positive integers, got {width:g} x {height:g}", path)
        check_image_size(int(width), int(height), f"frame {i}: the image size", path)
        sizes.append((int(width), int(height)))

        fl_x, fl_y = number(i, "fl_x"), number(i, "fl_y")
        angle_x, angle_y = number(i, "camera_angle_x"), number(i, "camera_angle_y")
        for key, angle in (("camera_angle_x", angle_x), ("camera_angle_y", angle_y)):
            # a field of view in radians: 0 is no view at all, pi or more is no pinhole camera
            if angle is not None and not 0.0 < angle < math.pi:
                raise WarptexError(f"frame {i}: {key} must be in (0, pi) radians, got {angle:g}", path)
        if fl_x is None and angle_x is not None:
            fl_x = 0.5 * width / math.tan(0.5 * angle_x)
        if fl_y is None and angle_y is not None:
            fl_y = 0.5 * height / math.tan(0.5 * angle_y)
        if fl_x is None and fl_y is None:
            raise WarptexError(f"frame {i}: missing focal length (fl_x or camera_angle_x)", path)
        fl_x = fl_y if fl_x is None else fl_x
        fl_y = fl_x if fl_y is None else fl_y
        if fl_x <= 0 or fl_y <= 0:
            raise WarptexError(f"frame {i}: focal length must be positive, got fl_x={fl_x:g} fl_y={fl_y:g}", path)
        cx, cy = number(i, "cx"), number(i, "cy")
        intrinsics.append((fl_x, fl_y, 0.5 * width if cx is None else cx, 0.5 * height if cy is None else cy))

        if "transform_matrix" not in frame:
            raise WarptexError(f"frame {i} ({frame.get('file_path')!r}) has no transform_matrix", path)
        try:
            matrix = np.asarray(frame["transform_matrix"], dtype=np.float64)
        except (TypeError, ValueError):
            raise WarptexError(f"frame {i}: transform_matrix is not a 4x4 array of numbers", path) from None
        if matrix.shape == (3, 4):
            matrix = np.vstack([matrix, [0.0, 0.0, 0.0, 1.0]])
        if matrix.shape != (4, 4):
            raise WarptexError(f"frame {i}: transform_matrix must be 4x4, got shape {matrix.shape}", path)
        if not np.all(np.isfinite(matrix)):
            raise WarptexError(f"frame {i}: transform_matrix contains NaN or infinite values", path)
        matrices.append(matrix)

    for i, size in enumerate(sizes):
        if size != sizes[0]:
            raise WarptexError(
                f"frame {i} ({frames[i].get('file_path')!r}) is {size[0]}x{size[1]} but frame 0 is "
                f"{sizes[0][0]}x{sizes[0][1]}; all frames must share one resolution", path)
    intrinsics = np.asarray(intrinsics, dtype=np.float64)
    _check_rotations(np.stack(matrices), path)
    names = [f.get("file_path") for f in frames if isinstance(f.get("file_path"), str) and f.get("file_path")]
    if len(names) > 1 and len(set(names)) == 1:
        import warnings

        warnings.warn(f"{path}: every frame names the same file_path {names[0]!r}: one image for "
                      f"{len(names)} different cameras", stacklevel=2)
    near, far = meta.get("near", 0.01), meta.get("far", 1000.0)
    try:
        cameras = Cameras(np.stack(matrices), *intrinsics.T, *sizes[0], near=near, far=far)
    except (WarptexError, TypeError, ValueError) as exc:
        raise WarptexError(getattr(exc, "problem", str(exc)), path) from None
    return cameras, frames


def save_cameras(path, cameras: Cameras, file_paths: Sequence[str] | None = None,
                 extra: dict | None = None, frame_extra: Sequence[dict] | None = None) -> None:
    """Write cameras as a nerfstudio / instant-ngp transforms.json, atomically.

    Each of fl_x, fl_y, cx, cy is written once at the top level when every frame shares it, per
    frame otherwise. `file_paths` (one per view, relative to the json's folder) default to
    "frame_00000.png"...; `extra` adds top-level keys, `frame_extra` per-frame keys (e.g. mask_path).
    """
    path = Path(path)
    views = len(cameras)
    if file_paths is None:
        file_paths = [f"frame_{i:05d}.png" for i in range(views)]
    if len(file_paths) != views:
        raise WarptexError(f"got {len(file_paths)} file_paths for {views} cameras", path)
    if frame_extra is not None and len(frame_extra) != views:
        raise WarptexError(f"got {len(frame_extra)} frame_extra dicts for {views} cameras", path)
    if extra and "frames" in extra:
        raise WarptexError("extra must not contain 'frames'", path)

    meta: dict = {"camera_model": "OPENCV", "w": cameras.width, "h": cameras.height}
    per_frame = {}
    for key, values in zip(_INTRINSIC_KEYS, (cameras.fx, cameras.fy, cameras.cx, cameras.cy)):
        if np.all(values == values[0]):
            meta[key] = float(values[0])
        else:
            per_frame[key] = values
    meta["near"], meta["far"] = cameras.near, cameras.far
    if extra:
        meta.update(extra)
    frames = []
    for i in range(views):
        frame = {"file_path": str(file_paths[i])}
        frame.update({key: float(values[i]) for key, values in per_frame.items()})
        frame["transform_matrix"] = cameras.camera_to_world[i].astype(np.float64).tolist()
        if frame_extra is not None:
            frame.update(frame_extra[i])
        frames.append(frame)
    meta["frames"] = frames

    text = json.dumps(meta, indent=2)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    from warptex.imageio import atomic_write  # temp file in the same folder, created with the umask

    def write(temp: str) -> None:
        with open(temp, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())

    atomic_write(path, write)


# ----------------------------------------------------------------------------------------------
# OpenCV convention


def cameras_from_opencv(world_to_camera, K, width: int, height: int, near: float = 0.01,
                        far: float = 1000.0, opencv_pixel_centers: bool = True) -> Cameras:
    """Cameras from OpenCV extrinsics and intrinsics (camera x right, y down, looking along +z).

    world_to_camera: [V,4,4] or [V,3,4] (or one [4,4]), or a pair (R [V,3,3], t [V,3]) with
    x_cam = R @ x_world + t. K: [V,3,3] or one [3,3] shared by all views, zero skew.
    opencv_pixel_centers: K follows OpenCV's rule that integer pixel coordinates are pixel centres
    (top-left pixel centre at (0,0)); warptex measures from the top-left corner, so cx, cy gain
    0.5. Pass False for K that is already corner-based (COLMAP, nerfstudio, cx = width/2).
    """
    is_pair = (isinstance(world_to_camera, (tuple, list)) and len(world_to_camera) == 2
               and np.shape(world_to_camera[0])[-2:] == (3, 3) and np.shape(world_to_camera[1])[-1:] == (3,))
    if is_pair:
        rotation = np.asarray(world_to_camera[0], dtype=np.float64)
        translation = np.asarray(world_to_camera[1], dtype=np.float64)
        if rotation.ndim == 2:
            rotation, translation = rotation[None], translation.reshape(1, 3)
        if rotation.shape[1:] != (3, 3) or translation.shape != (len(rotation), 3):
            raise WarptexError(f"R must be [V,3,3] and t [V,3], got {rotation.shape} and {translation.shape}")
        extrinsics = np.concatenate([rotation, translation[:, :, None]], axis=2)
    else:
        extrinsics = np.asarray(world_to_camera, dtype=np.float64)
        if extrinsics.ndim == 2:
            extrinsics = extrinsics[None]
    if extrinsics.ndim != 3 or extrinsics.shape[1:] not in ((3, 4), (4, 4)):
        raise WarptexError(f"world_to_camera must be [V,4,4] or [V,3,4], got {extrinsics.shape}")
    views = len(extrinsics)
    w2c = np.tile(np.eye(4), (views, 1, 1))
    w2c[:, :3, :] = extrinsics[:, :3, :]
    if not np.all(np.isfinite(w2c)) or np.any(np.abs(np.linalg.det(w2c[:, :3, :3])) < 1e-12):
        raise WarptexError("world_to_camera must be finite and invertible")

    K = np.asarray(K, dtype=np.float64)
    if K.shape == (3, 3):
        K = np.broadcast_to(K, (views, 3, 3))
    if K.shape != (views, 3, 3):
        raise WarptexError(f"K must be [3,3] or [{views},3,3], got {K.shape}")
    if not np.allclose(K[:, 2], [0.0, 0.0, 1.0]) or np.any(K[:, 1, 0] != 0):
        raise WarptexError("K must be upper triangular with last row [0, 0, 1]")
    if np.any(np.abs(K[:, 0, 1]) > 1e-9 * np.abs(K[:, 0, 0])):
        raise WarptexError("K has a non-zero skew K[0,1]; warptex cameras have square pixel axes")
    shift = 0.5 if opencv_pixel_centers else 0.0
    camera_to_world = np.linalg.inv(w2c) @ _FLIP_YZ
    return Cameras(camera_to_world, K[:, 0, 0], K[:, 1, 1], K[:, 0, 2] + shift, K[:, 1, 2] + shift,
                   width, height, near, far)


def to_opencv(cameras: Cameras, opencv_pixel_centers: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(world_to_camera [V,4,4] float32 with OpenCV axes, K [V,3,3] float32); the inverse of
    `cameras_from_opencv` with the same `opencv_pixel_centers`."""
    w2c = _FLIP_YZ @ np.linalg.inv(cameras.camera_to_world.astype(np.float64))
    shift = 0.5 if opencv_pixel_centers else 0.0
    K = np.zeros((len(cameras), 3, 3), np.float64)
    K[:, 0, 0], K[:, 1, 1] = cameras.fx, cameras.fy
    K[:, 0, 2], K[:, 1, 2] = cameras.cx.astype(np.float64) - shift, cameras.cy.astype(np.float64) - shift
    K[:, 2, 2] = 1.0
    return w2c.astype(np.float32), K.astype(np.float32)


# ----------------------------------------------------------------------------------------------
# Generators around a bounding sphere


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """[V,4,4] float32 OpenGL camera-to-world matrices of cameras at eye [V,3] looking at target
    ([3] or [V,3]), image up as close to `up` as possible.

    Looking straight along `up` leaves the roll undefined; there the image up is the world -z
    axis when looking down and +z when looking up, the limit of a camera approaching the pole
    from the +z side.
    """
    eye = np.atleast_2d(np.asarray(eye, dtype=np.float64))
    target = np.broadcast_to(np.asarray(target, dtype=np.float64), eye.shape)
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    forward = target - eye
    length = np.linalg.norm(forward, axis=1, keepdims=True)
    if np.any(length <= 0):
        raise WarptexError("a camera's eye coincides with its target")
    forward /= length
    right = np.cross(forward, up)
    norm = np.linalg.norm(right, axis=1)
    pole = norm < 1e-6
    if np.any(pole):
        # The fallback up is chosen orthogonal to `up` so the cross product cannot vanish again.
        helper = np.array([0.0, 0.0, 1.0]) if abs(up[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        helper = helper - up * (helper @ up)
        helper /= np.linalg.norm(helper)
        sign = np.sign(forward[pole] @ up)[:, None]
        right[pole] = np.cross(forward[pole], sign * helper)
        norm = np.linalg.norm(right, axis=1)
    right /= norm[:, None]
    camera_up = np.cross(right, forward)
    out = np.tile(np.eye(4), (len(eye), 1, 1))
    out[:, :3, 0], out[:, :3, 1], out[:, :3, 2], out[:, :3, 3] = right, camera_up, -forward, eye
    return out.astype(np.float32)


def _framed(center, radius, directions: np.ndarray, width: int, height: int, fov_deg: float,
            margin: float) -> Cameras:
    """Cameras at center + distance * directions [V,3] (unit, pointing from the centre to the
    camera) looking at the centre, far enough for the sphere to fit the shorter image side."""
    center = np.asarray(center, dtype=np.float64).reshape(-1)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise WarptexError(f"sphere center must be 3 finite numbers, got {center}")
    if not (radius > 0 and math.isfinite(radius)):
        raise WarptexError(f"sphere radius must be positive and finite, got {radius!r}")
    if not 0 < fov_deg < 180:
        raise WarptexError(f"fov_deg must be in (0, 180), got {fov_deg!r}")
    if not margin >= 1:
        raise WarptexError(f"margin must be >= 1, got {margin!r}")
    half_fov = math.radians(fov_deg) / 2
    # The sphere's silhouette has half-angle asin(radius / distance) = asin(sin(half_fov) / margin),
    # strictly inside the half field of view for margin > 1.
    distance = radius / math.sin(half_fov) * margin
    focal = 0.5 * min(width, height) / math.tan(half_fov)
    eye = center + distance * directions
    return Cameras(look_at(eye, center), focal, focal, 0.5 * width, 0.5 * height, width, height,
                   near=0.5 * (distance - radius), far=2.0 * (distance + radius))


def _directions(elevation_rad: np.ndarray, azimuth_rad: np.ndarray) -> np.ndarray:
    # Azimuth 0 puts the camera on the +z side of the centre, 90 degrees on the +x side.
    return np.stack([np.cos(elevation_rad) * np.sin(azimuth_rad), np.sin(elevation_rad),
                     np.cos(elevation_rad) * np.cos(azimuth_rad)], axis=-1)


def orbit_cameras(center, radius: float, elevations_deg: Sequence[float] = (0.0, 30.0, -20.0),
                  azimuths: int | Sequence[float] = 8, width: int = 512, height: int = 512,
                  fov_deg: float = 40.0, margin: float = 1.1, azimuth_offset_deg: float = 0.0) -> Cameras:
    """Rings of views around a bounding sphere (center [3], radius), world up +y.

    One ring per elevation (degrees above the centre's horizontal plane), each with `azimuths`
    evenly spaced views (or the given azimuths in degrees; 0 = on the +z side, 90 = +x), ordered
    elevation-major. fov_deg spans the shorter image side; the camera distance is
    radius / sin(fov/2) * margin so the whole sphere is in view.
    """
    if isinstance(azimuths, (int, np.integer)):
        if azimuths < 1:
            raise WarptexError(f"azimuths must be >= 1, got {azimuths}")
        azimuths = np.arange(azimuths) * (360.0 / azimuths)
    azimuth = np.radians(np.asarray(azimuths, dtype=np.float64).reshape(-1) + azimuth_offset_deg)
    elevation = np.radians(np.asarray(elevations_deg, dtype=np.float64).reshape(-1))
    if azimuth.size == 0 or elevation.size == 0:
        raise WarptexError("orbit_cameras needs at least one elevation and one azimuth")
    elevation_grid, azimuth_grid = np.meshgrid(elevation, azimuth, indexing="ij")
    directions = _directions(elevation_grid.reshape(-1), azimuth_grid.reshape(-1))
    return _framed(center, radius, directions, width, height, fov_deg, margin)


def fibonacci_cameras(center, radius: float, count: int, width: int = 512, height: int = 512,
                      fov_deg: float = 40.0, margin: float = 1.1) -> Cameras:
    """`count` views spread near-uniformly over the sphere of directions (golden-angle spiral from
    the top down), framed like `orbit_cameras`."""
    if count < 1:
        raise WarptexError(f"count must be >= 1, got {count}")
    i = np.arange(count, dtype=np.float64)
    y = 1.0 - 2.0 * (i + 0.5) / count  # equal-area bands: uniform in y is uniform on the sphere
    ring = np.sqrt(np.maximum(0.0, 1.0 - y * y))
    angle = i * math.pi * (3.0 - math.sqrt(5.0))
    directions = np.stack([ring * np.sin(angle), y, ring * np.cos(angle)], axis=1)
    return _framed(center, radius, directions, width, height, fov_deg, margin)


def random_cameras(center, radius: float, count: int, width: int = 512, height: int = 512,
                   fov_deg: float = 40.0, seed: int = 0, margin: float = 1.1,
                   elevation_range_deg: tuple[float, float] = (-90.0, 90.0)) -> Cameras:
    """`count` views in directions drawn uniformly over the sphere (or over the band between the
    elevations of `elevation_range_deg`), reproducible from `seed`, framed like `orbit_cameras`."""
    if count < 1:
        raise WarptexError(f"count must be >= 1, got {count}")
    low, high = sorted(elevation_range_deg)
    if low < -90 or high > 90:
        raise WarptexError(f"elevation_range_deg must lie within [-90, 90], got {elevation_range_deg}")
    rng = np.random.default_rng(seed)
    y = rng.uniform(math.sin(math.radians(low)), math.sin(math.radians(high)), count)
    azimuth = rng.uniform(0.0, 2.0 * math.pi, count)
    directions = _directions(np.arcsin(np.clip(y, -1.0, 1.0)), azimuth)
    return _framed(center, radius, directions, width, height, fov_deg, margin)
