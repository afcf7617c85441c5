"""Tile rasterizer (visibility buffer) and G-buffer of the engine; kernels in kernels/raster.py and
kernels/gbuffer.py, every stage one launch over all views of a batch."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from warptex.kernels import gbuffer as gbuffer_kernels
from warptex.kernels import raster as raster_kernels

__all__ = ["VisibilityBuffer", "GBuffer", "TileRasterizer", "gbuffer"]


@dataclass
class VisibilityBuffer:
    """Flat per-pixel buffers of length V*H*W, pixel p = (v*H + y)*W + x, y = 0 at the top."""

    triangle: wp.array  # int32, triangle index into the mesh, -1 = background
    barycentric: wp.array  # vec2 (b1, b2) of the original triangle, b0 = 1-b1-b2, perspective-correct
    depth: wp.array  # float32 camera-space depth -zc, inf on background
    views: int
    height: int
    width: int


@dataclass
class GBuffer:
    """Flat per-pixel buffers of length V*H*W, same indexing as VisibilityBuffer."""

    triangle: wp.array | None  # int32, -1 background (the Warp engine drops it once its uv map is built)
    material: wp.array  # int32, -1 background
    position: wp.array  # vec3 world
    normal: wp.array  # vec3 world, unit, flipped to face the camera (two-sided)
    uv: wp.array  # vec2 glTF convention; (0,0) where the triangle has no uv
    uv_dx: wp.array  # vec2 d uv / d pixel x, analytic; 0 where no uv
    uv_dy: wp.array  # vec2 d uv / d pixel y
    depth: wp.array | None  # float32 camera-space depth, inf on background (the Warp engine drops it)
    views: int
    height: int
    width: int
    tangent: wp.array | None = None  # vec4 world tangent + bitangent sign (w 0: none); None: no normal
    # maps (the engine drops it once kernels.gbuffer.apply_normal_map has mapped `normal`)
    # Set by the engine that owns the G-buffer: its camera centres, and its cache of raw
    # roughness / metallic samples with the map versions it holds and the versions last rendered.
    camera_centers: wp.array | None = None
    sample_cache: wp.array | None = None
    cache_versions: tuple | None = None
    last_versions: tuple | None = None


def _camera_arrays(world_to_camera, intrinsics) -> tuple[np.ndarray, np.ndarray]:
    world_to_camera = np.asarray(world_to_camera, dtype=np.float32).reshape(-1, 4, 4)
    intrinsics = np.asarray(intrinsics, dtype=np.float32).reshape(-1, 4)
    if len(world_to_camera) != len(intrinsics):
        raise ValueError(f"{len(world_to_camera)} world_to_camera matrices but {len(intrinsics)} intrinsics rows")
    return world_to_camera, intrinsics


class TileRasterizer:
    """Rasterizes a triangle mesh into a VisibilityBuffer for a batch of pinhole views.

    Coverage uses 8-bit sub-pixel fixed point, exact int64 edge functions and the top-left rule, so
    a closed tessellation covers every pixel exactly once. Triangles crossing the near plane are
    clipped (at most 2 sub-triangles each); depth > far is rejected per pixel. Intermediate buffers
    are kept between calls; outputs are fresh arrays each call.
    """

    def __init__(self, device: str, tile_size: int = 16):
        if tile_size < 1:
            raise ValueError(f"tile_size must be positive, got {tile_size}")
        self.device = wp.get_device(device)
        self.tile_size = int(tile_size)
        self._buffers: dict[str, wp.array] = {}
        self.coverage_count: wp.array | None = None
        """[V*H*W] int32 of the last call: sub-triangles whose coverage test passed at each pixel
        (before the depth test); 1 everywhere inside a closed, non-overlapping surface."""
        self.tile_entries = 0  # total (tile, sub-triangle) pairs of the last call

    def _buffer(self, name: str, size: int, dtype) -> wp.array:
        """A cached device array of at least `size` elements, grown on demand."""
        buf = self._buffers.get(name)
        if buf is None or buf.size < size or buf.dtype != dtype:
            buf = wp.empty(max(size, 1), dtype=dtype, device=self.device)
            self._buffers[name] = buf
        return buf[:size] if size else buf[:0]

    def rasterize(
        self,
        positions: wp.array,
        triangles: wp.array,
        world_to_camera: np.ndarray,
        intrinsics: np.ndarray,
        width: int,
        height: int,
        near: float,
        far: float,
        cull_backfaces: bool = False,
    ) -> VisibilityBuffer:
        """Visibility buffer of `triangles` seen from every view.

        positions: wp.array(vec3) [N] world. triangles: wp.array(vec3i) [T].
        world_to_camera: [V,4,4] float32, OpenGL camera axes (looks along -z, y up).
        intrinsics: [V,4] float32 (fx, fy, cx, cy) in pixels, cx, cy from the top-left corner.
        cull_backfaces: drop triangles whose clockwise side faces the camera (glTF front = CCW).
        """
        world_to_camera, intrinsics = _camera_arrays(world_to_camera, intrinsics)
        device = self.device
        views, width, height = len(world_to_camera), int(width), int(height)
        num_vertices, num_triangles = positions.shape[0], triangles.shape[0]
        ts = self.tile_size
        tiles_x, tiles_y = -(-width // ts), -(-height // ts)
        num_tiles = views * tiles_x * tiles_y
        num_slots = raster_kernels.SLOTS_PER_TRIANGLE * views * num_triangles

        w2c = wp.array(world_to_camera.astype(np.float64), dtype=wp.mat44d, device=device)
        intr = wp.array(intrinsics.astype(np.float64), dtype=wp.vec4d, device=device)
        camera_points = self._buffer("camera_points", views * num_vertices, wp.vec3d)
        screen_points = self._buffer("screen_points", views * num_vertices, wp.vec2i)
        slot_x = self._buffer("slot_x", num_slots, wp.vec3i)
        slot_y = self._buffer("slot_y", num_slots, wp.vec3i)
        slot_box = self._buffer("slot_box", num_slots, wp.vec4i)
        depth_planes = self._buffer("depth_planes", views * num_triangles, wp.vec3)
        tile_counts = self._buffer("tile_counts", num_tiles, wp.int32)
        tile_ends = self._buffer("tile_ends", num_tiles, wp.int32)

        n_pixels = views * height * width
        triangle = wp.empty(n_pixels, dtype=wp.int32, device=device)
        barycentric = wp.empty(n_pixels, dtype=wp.vec2, device=device)
        depth = wp.empty(n_pixels, dtype=wp.float32, device=device)
        coverage = wp.empty(n_pixels, dtype=wp.int32, device=device)

        wp.launch(
            raster_kernels.transform_vertices,
            dim=views * num_vertices,
            inputs=[positions, w2c, intr, num_vertices],
            outputs=[camera_points, screen_points],
            device=device,
        )
        wp.launch(
            raster_kernels.setup_triangles,
            dim=views * num_triangles,
            inputs=[triangles, camera_points, screen_points, intr, num_vertices, num_triangles, width, height,
                    float(near), float(far), int(bool(cull_backfaces))],
            outputs=[slot_x, slot_y, slot_box, depth_planes],
            device=device,
        )  # fmt: skip
        tile_counts.zero_()
        tile_list = self._buffer("tile_list", 0, wp.int32)
        bin_args = [slot_x, slot_y, slot_box, 2 * num_triangles, ts, tiles_x, tiles_y]
        wp.launch(raster_kernels.bin_triangles, dim=num_slots, inputs=[*bin_args, 0, tile_counts, tile_ends, tile_list],
                  device=device)  # fmt: skip
        wp.utils.array_scan(tile_counts, tile_ends, inclusive=True)
        # the one host sync of a call: the list length sizes the list buffer
        total = int(tile_ends[num_tiles - 1 : num_tiles].numpy()[0]) if num_tiles else 0
        self.tile_entries = total
        tile_list = self._buffer("tile_list", total, wp.int32)
        wp.launch(raster_kernels.bin_triangles, dim=num_slots, inputs=[*bin_args, 1, tile_counts, tile_ends, tile_list],
                  device=device)  # fmt: skip
        wp.launch(
            raster_kernels.rasterize_tiles,
            dim=num_tiles * ts * ts,
            inputs=[slot_x, slot_y, slot_box, depth_planes, triangles, camera_points, intr, tile_ends, tile_list,
                    num_vertices, num_triangles, width, height, ts, tiles_x, tiles_y, float(far)],
            outputs=[triangle, barycentric, depth, coverage],
            device=device,
        )  # fmt: skip
        self.coverage_count = coverage
        return VisibilityBuffer(triangle, barycentric, depth, views, height, width)


def gbuffer(
    vis: VisibilityBuffer,
    positions: wp.array,
    triangles: wp.array,
    corner_uvs: wp.array,
    corner_normals: wp.array,
    material_ids: wp.array,
    has_uv: wp.array,
    camera_centers: wp.array,
    world_to_camera: np.ndarray,
    intrinsics: np.ndarray,
    corner_tangents: wp.array | None = None,
) -> GBuffer:
    """Surface attributes of every pixel of `vis`, on vis's device.

    positions: wp.array(vec3) [N]; triangles: wp.array(vec3i) [T]; corner_uvs: wp.array(vec2) [3T]
    (corner k of triangle t at 3t+k); corner_normals: wp.array(vec3) [3T]; material_ids, has_uv:
    wp.array(int32) [T]; camera_centers: wp.array(vec3) [V] world; world_to_camera [V,4,4] and
    intrinsics [V,4] float32 as given to TileRasterizer.rasterize. corner_tangents:
    wp.array(vec4) [3T] (xyz, w = bitangent sign, 0 = none) when the scene has normal maps; the
    G-buffer's `tangent` is None without them.
    """
    world_to_camera, intrinsics = _camera_arrays(world_to_camera, intrinsics)
    device = vis.triangle.device
    n = vis.views * vis.height * vis.width
    out = [
        wp.empty(n, dtype=dtype, device=device)
        for dtype in (wp.int32, wp.int32, wp.vec3, wp.vec3, wp.vec2, wp.vec2, wp.vec2, wp.float32)
    ]
    has_tangents = corner_tangents is not None
    tangent = wp.empty(n if has_tangents else 1, dtype=wp.vec4, device=device)
    if not has_tangents:
        corner_tangents = wp.zeros(1, dtype=wp.vec4, device=device)
    wp.launch(
        gbuffer_kernels.build_gbuffer,
        dim=n,
        inputs=[vis.triangle, vis.barycentric, vis.depth, positions, triangles, corner_uvs, corner_normals,
                material_ids, has_uv, corner_tangents, int(has_tangents), camera_centers, wp.array(world_to_camera, dtype=wp.mat44, device=device),
                wp.array(intrinsics, dtype=wp.vec4, device=device), vis.height, vis.width],
        outputs=out + [tangent],
        device=device,
    )  # fmt: skip
    triangle, material, position, normal, uv, uv_dx, uv_dy, depth = out
    return GBuffer(triangle, material, position, normal, uv, uv_dx, uv_dy, depth, vis.views, vis.height, vis.width,
                   tangent=tangent if has_tangents else None)
