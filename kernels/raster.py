"""Tile rasterizer kernels: vertex transform, near-clipped triangle setup, tile binning and the
per-pixel coverage + depth test; each stage is one launch over all views of a batch."""
import warp as wp

# fuse_fp off: the fixed-point snap of every vertex must be bit-identical on CPU, on CUDA and in the
# numpy reference; an FMA contraction moves the last bit of a projection and can flip a snap.
wp.set_module_options({"enable_backward": False, "fuse_fp": False})

SUBPIXEL = wp.constant(256)  # 8 bits of sub-pixel precision, as D3D/GL hardware
HALF_SUBPIXEL = wp.constant(128)
# Snapped coordinates are clamped to +-2^30 (= +-2^22 px): edge-function products then stay below
# 2^62 and fit int64 exactly. Vertices beyond that guard band are clamped (known limit).
GUARD = wp.constant(wp.float64(1073741824.0))
SLOTS_PER_TRIANGLE = 2  # a triangle clipped by the near plane is a quad = 2 triangles
EMPTY_BOX = wp.constant(wp.vec4i(0, 0, -1, -1))


@wp.func
def snap(value: wp.float64) -> wp.int32:
    """Pixel coordinate -> fixed point (round half up, so numpy's floor(x + 0.5) matches)."""
    s = wp.floor(value * wp.float64(256.0) + wp.float64(0.5))
    return wp.int32(wp.clamp(s, -GUARD, GUARD))


@wp.func
def project_snapped(p: wp.vec3d, intrinsics: wp.vec4d, depth: wp.float64) -> wp.vec2i:
    px = intrinsics[2] + intrinsics[0] * p[0] / depth
    py = intrinsics[3] - intrinsics[1] * p[1] / depth
    return wp.vec2i(snap(px), snap(py))


@wp.func
def clip_point(inside: wp.vec3d, outside: wp.vec3d, near: wp.float64, intrinsics: wp.vec4d) -> wp.vec2i:
    """Near-plane crossing of an edge, always walked inside -> outside: the two triangles sharing
    the edge then compute the bit-identical point and stay watertight."""
    da = -inside[2]
    db = -outside[2]
    t = (da - near) / (da - db)
    p = wp.vec3d(inside[0] + t * (outside[0] - inside[0]), inside[1] + t * (outside[1] - inside[1]), -near)
    return project_snapped(p, intrinsics, near)


@wp.func
def edge_inside(ax: wp.int32, ay: wp.int32, bx: wp.int32, by: wp.int32, px: wp.int64, py: wp.int64) -> bool:
    """Edge a->b of a positively oriented triangle (y down) passes the sample at (px, py)?
    Exact int64 arithmetic; a sample exactly on the edge belongs to it only for top or left edges."""
    dx = wp.int64(bx) - wp.int64(ax)
    dy = wp.int64(by) - wp.int64(ay)
    e = dx * (py - wp.int64(ay)) - dy * (px - wp.int64(ax))
    if e > wp.int64(0):
        return True
    if e == wp.int64(0):
        return dy < wp.int64(0) or (dy == wp.int64(0) and dx > wp.int64(0))
    return False


@wp.func
def covers(xs: wp.vec3i, ys: wp.vec3i, px: wp.int64, py: wp.int64) -> bool:
    return (
        edge_inside(xs[1], ys[1], xs[2], ys[2], px, py)
        and edge_inside(xs[2], ys[2], xs[0], ys[0], px, py)
        and edge_inside(xs[0], ys[0], xs[1], ys[1], px, py)
    )


@wp.func
def edge_max_nonnegative(
    ax: wp.int32, ay: wp.int32, bx: wp.int32, by: wp.int32, x0: wp.int64, y0: wp.int64, x1: wp.int64, y1: wp.int64
) -> bool:
    """Could any sample of the rectangle [x0,x1]x[y0,y1] pass edge a->b? (max of a linear function)."""
    dx = wp.int64(bx) - wp.int64(ax)
    dy = wp.int64(by) - wp.int64(ay)
    px = x1
    if dy > wp.int64(0):
        px = x0
    py = y0
    if dx > wp.int64(0):
        py = y1
    return dx * (py - wp.int64(ay)) - dy * (px - wp.int64(ax)) >= wp.int64(0)


@wp.func
def pixel_center(pixel: int) -> wp.int64:
    return wp.int64(pixel * SUBPIXEL + HALF_SUBPIXEL)


@wp.func
def store_slot(
    a: wp.vec2i,
    b: wp.vec2i,
    c: wp.vec2i,
    width: int,
    height: int,
    slot: int,
    slot_x: wp.array(dtype=wp.vec3i),
    slot_y: wp.array(dtype=wp.vec3i),
    slot_box: wp.array(dtype=wp.vec4i),
):
    """Orient (a, b, c) positively (two-sided: facing is decided from the 3D triangle) and store it
    with its inclusive pixel bounding box clamped to the image; degenerate or off-screen -> empty."""
    ax = wp.int64(a[0])
    ay = wp.int64(a[1])
    area = (wp.int64(b[0]) - ax) * (wp.int64(c[1]) - ay) - (wp.int64(b[1]) - ay) * (wp.int64(c[0]) - ax)
    p1 = b
    p2 = c
    if area < wp.int64(0):
        p1 = c
        p2 = b
    slot_x[slot] = wp.vec3i(a[0], p1[0], p2[0])
    slot_y[slot] = wp.vec3i(a[1], p1[1], p2[1])
    lo_x = wp.min(wp.min(a[0], b[0]), c[0])
    hi_x = wp.max(wp.max(a[0], b[0]), c[0])
    lo_y = wp.min(wp.min(a[1], b[1]), c[1])
    hi_y = wp.max(wp.max(a[1], b[1]), c[1])
    # pixel x is a candidate iff its centre x*256+128 lies in [lo_x, hi_x]; exact in float64
    x0 = wp.max(wp.int32(wp.ceil(wp.float64(lo_x - HALF_SUBPIXEL) / wp.float64(256.0))), 0)
    x1 = wp.min(wp.int32(wp.floor(wp.float64(hi_x - HALF_SUBPIXEL) / wp.float64(256.0))), width - 1)
    y0 = wp.max(wp.int32(wp.ceil(wp.float64(lo_y - HALF_SUBPIXEL) / wp.float64(256.0))), 0)
    y1 = wp.min(wp.int32(wp.floor(wp.float64(hi_y - HALF_SUBPIXEL) / wp.float64(256.0))), height - 1)
    if area == wp.int64(0) or x0 > x1 or y0 > y1:
        slot_box[slot] = EMPTY_BOX
    else:
        slot_box[slot] = wp.vec4i(x0, y0, x1, y1)


@wp.kernel(enable_backward=False)
def transform_vertices(
    positions: wp.array(dtype=wp.vec3),  # [N] world
    world_to_camera: wp.array(dtype=wp.mat44d),  # [V]
    intrinsics: wp.array(dtype=wp.vec4d),  # [V] fx, fy, cx, cy
    num_vertices: int,
    camera_points: wp.array(dtype=wp.vec3d),  # [V*N] out, camera space
    screen_points: wp.array(dtype=wp.vec2i),  # [V*N] out, fixed point (0,0 behind the camera)
):
    tid = wp.tid()
    v = tid // num_vertices
    x = positions[tid - v * num_vertices]
    x0 = wp.float64(x[0])
    x1 = wp.float64(x[1])
    x2 = wp.float64(x[2])
    m = world_to_camera[v]
    c = wp.vec3d(
        m[0, 0] * x0 + m[0, 1] * x1 + m[0, 2] * x2 + m[0, 3],
        m[1, 0] * x0 + m[1, 1] * x1 + m[1, 2] * x2 + m[1, 3],
        m[2, 0] * x0 + m[2, 1] * x1 + m[2, 2] * x2 + m[2, 3],
    )
    camera_points[tid] = c
    depth = -c[2]
    s = wp.vec2i(0, 0)
    if depth > wp.float64(0.0):
        s = project_snapped(c, intrinsics[v], depth)
    screen_points[tid] = s


@wp.kernel(enable_backward=False)
def setup_triangles(
    triangles: wp.array(dtype=wp.vec3i),  # [T]
    camera_points: wp.array(dtype=wp.vec3d),  # [V*N]
    screen_points: wp.array(dtype=wp.vec2i),  # [V*N]
    intrinsics: wp.array(dtype=wp.vec4d),  # [V]
    num_vertices: int,
    num_triangles: int,
    width: int,
    height: int,
    near: wp.float64,
    far: wp.float64,
    cull_backfaces: int,
    slot_x: wp.array(dtype=wp.vec3i),  # [2*V*T] out, fixed-point x of the 3 corners
    slot_y: wp.array(dtype=wp.vec3i),  # [2*V*T] out
    slot_box: wp.array(dtype=wp.vec4i),  # [2*V*T] out, inclusive pixel box (x0, y0, x1, y1), empty if x1 < x0
    depth_planes: wp.array(dtype=wp.vec3),  # [V*T] out, q with 1/depth = q.r (zero if dropped)
):
    """Slot 2*(v*T+t)+j, j in {0,1}, holds sub-triangle j of triangle t clipped to the near plane.
    For the camera ray r = ((px-cx)/fx, -(py-cy)/fy, -1) of a pixel, 1/depth = q.r on the plane of
    the ORIGINAL triangle, valid whether or not it was clipped (clipping keeps the plane)."""
    tid = wp.tid()
    v = tid // num_triangles
    tri = triangles[tid - v * num_triangles]
    base = v * num_vertices
    p0 = camera_points[base + tri[0]]
    p1 = camera_points[base + tri[1]]
    p2 = camera_points[base + tri[2]]
    s0 = 2 * tid
    slot_box[s0] = EMPTY_BOX
    slot_box[s0 + 1] = EMPTY_BOX
    depth_planes[tid] = wp.vec3(0.0)

    d = wp.vec3d(-p0[2], -p1[2], -p2[2])
    det = wp.dot(p0, wp.cross(p1, p2))  # < 0: the camera sees the counter-clockwise (front) side
    keep = True
    if d[0] < near and d[1] < near and d[2] < near:
        keep = False
    if d[0] > far and d[1] > far and d[2] > far:
        keep = False
    if det == wp.float64(0.0) or (cull_backfaces != 0 and det > wp.float64(0.0)):
        keep = False
    if keep:
        # ray-plane intersection: 1/depth = (n.r)/det with the area normal n = (P1-P0)x(P2-P0)
        q = wp.cross(p1 - p0, p2 - p0) / det
        depth_planes[tid] = wp.vec3(wp.float32(q[0]), wp.float32(q[1]), wp.float32(q[2]))

        intr = intrinsics[v]
        corners = wp.matrix_from_rows(p0, p1, p2)
        sa = screen_points[base + tri[0]]
        sb = screen_points[base + tri[1]]
        sc = screen_points[base + tri[2]]
        sx = wp.vec3i(sa[0], sb[0], sc[0])
        sy = wp.vec3i(sa[1], sb[1], sc[1])
        # Sutherland-Hodgman against depth >= near: 3 corners in, 3 or 4 out, winding kept
        poly_x = wp.vec4i(0, 0, 0, 0)
        poly_y = wp.vec4i(0, 0, 0, 0)
        n = int(0)
        for k in range(3):
            kn = (k + 1) % 3
            in_k = d[k] >= near
            in_n = d[kn] >= near
            if in_k:
                poly_x[n] = sx[k]
                poly_y[n] = sy[k]
                n += 1
            if in_k != in_n:
                cp = wp.vec2i(0, 0)
                if in_k:
                    cp = clip_point(corners[k], corners[kn], near, intr)
                else:
                    cp = clip_point(corners[kn], corners[k], near, intr)
                poly_x[n] = cp[0]
                poly_y[n] = cp[1]
                n += 1
        a = wp.vec2i(poly_x[0], poly_y[0])
        c = wp.vec2i(poly_x[2], poly_y[2])
        store_slot(a, wp.vec2i(poly_x[1], poly_y[1]), c, width, height, s0, slot_x, slot_y, slot_box)
        if n == 4:
            store_slot(a, c, wp.vec2i(poly_x[3], poly_y[3]), width, height, s0 + 1, slot_x, slot_y, slot_box)


@wp.kernel(enable_backward=False)
def bin_triangles(
    slot_x: wp.array(dtype=wp.vec3i),  # [S]
    slot_y: wp.array(dtype=wp.vec3i),  # [S]
    slot_box: wp.array(dtype=wp.vec4i),  # [S]
    slots_per_view: int,
    tile_size: int,
    tiles_x: int,
    tiles_y: int,
    fill: int,
    tile_counts: wp.array(dtype=wp.int32),  # [V*tiles_y*tiles_x] in/out
    tile_ends: wp.array(dtype=wp.int32),  # [V*tiles_y*tiles_x] inclusive scan of the counts
    tile_list: wp.array(dtype=wp.int32),  # [total] out (fill=1): slot ids, grouped by tile
):
    """fill=0: count the slots touching each tile. fill=1: same walk, each slot takes a place in its
    tiles' lists by counting the (zeroed on return) counts back down. One kernel for both passes so
    they visit exactly the same tiles."""
    s = wp.tid()
    box = slot_box[s]
    if box[2] < box[0]:
        return
    v = s // slots_per_view
    xs = slot_x[s]
    ys = slot_y[s]
    for ty in range(box[1] // tile_size, box[3] // tile_size + 1):
        y0 = pixel_center(wp.max(ty * tile_size, box[1]))
        y1 = pixel_center(wp.min(ty * tile_size + tile_size - 1, box[3]))
        for tx in range(box[0] // tile_size, box[2] // tile_size + 1):
            x0 = pixel_center(wp.max(tx * tile_size, box[0]))
            x1 = pixel_center(wp.min(tx * tile_size + tile_size - 1, box[2]))
            # skip tiles the bounding box touches but the triangle does not (long thin triangles)
            if (
                edge_max_nonnegative(xs[1], ys[1], xs[2], ys[2], x0, y0, x1, y1)
                and edge_max_nonnegative(xs[2], ys[2], xs[0], ys[0], x0, y0, x1, y1)
                and edge_max_nonnegative(xs[0], ys[0], xs[1], ys[1], x0, y0, x1, y1)
            ):
                tile = (v * tiles_y + ty) * tiles_x + tx
                if fill == 0:
                    wp.atomic_add(tile_counts, tile, 1)
                else:
                    k = wp.atomic_sub(tile_counts, tile, 1)
                    tile_list[tile_ends[tile] - k] = s


@wp.kernel(enable_backward=False)
def rasterize_tiles(
    slot_x: wp.array(dtype=wp.vec3i),  # [S]
    slot_y: wp.array(dtype=wp.vec3i),  # [S]
    slot_box: wp.array(dtype=wp.vec4i),  # [S]
    depth_planes: wp.array(dtype=wp.vec3),  # [V*T]
    triangles: wp.array(dtype=wp.vec3i),  # [T]
    camera_points: wp.array(dtype=wp.vec3d),  # [V*N]
    intrinsics: wp.array(dtype=wp.vec4d),  # [V]
    tile_ends: wp.array(dtype=wp.int32),  # [V*tiles_y*tiles_x]
    tile_list: wp.array(dtype=wp.int32),
    num_vertices: int,
    num_triangles: int,
    width: int,
    height: int,
    tile_size: int,
    tiles_x: int,
    tiles_y: int,
    far: float,
    triangle_out: wp.array(dtype=wp.int32),  # [V*H*W] -1 background
    barycentric_out: wp.array(dtype=wp.vec2),  # [V*H*W] (b1, b2)
    depth_out: wp.array(dtype=wp.float32),  # [V*H*W] inf background
    coverage_count: wp.array(dtype=wp.int32),  # [V*H*W] slots whose coverage test passed (debug)
):
    """One thread per pixel of a tile (consecutive threads share a tile and walk the same list).
    The depth test runs in float32; equal depths: the smaller triangle id wins, so the result does
    not depend on list order. The winner's barycentrics and depth are then evaluated once in float64
    (b_k = L_k / sum L, L = adj([P0 P1 P2]) r) so they stay exact for small, distant triangles."""
    tid = wp.tid()
    tile_pixels = tile_size * tile_size
    tile = tid // tile_pixels
    local = tid - tile * tile_pixels
    v = tile // (tiles_x * tiles_y)
    rem = tile - v * tiles_x * tiles_y
    ty = rem // tiles_x
    tx = rem - ty * tiles_x
    x = tx * tile_size + local % tile_size
    y = ty * tile_size + local // tile_size
    if x >= width or y >= height:
        return
    px = pixel_center(x)
    py = pixel_center(y)
    intr = intrinsics[v]
    ray = wp.vec3(
        (float(x) + 0.5 - wp.float32(intr[2])) / wp.float32(intr[0]),
        -(float(y) + 0.5 - wp.float32(intr[3])) / wp.float32(intr[1]),
        -1.0,
    )
    start = int(0)
    if tile > 0:
        start = tile_ends[tile - 1]
    best = int(-1)
    best_depth = float(wp.inf)
    count = int(0)
    for i in range(start, tile_ends[tile]):
        s = tile_list[i]
        box = slot_box[s]
        if x >= box[0] and x <= box[2] and y >= box[1] and y <= box[3]:
            if covers(slot_x[s], slot_y[s], px, py):
                count += 1
                t = s // 2 - v * num_triangles
                inv_depth = wp.dot(depth_planes[s // 2], ray)
                if inv_depth > 0.0:
                    depth = 1.0 / inv_depth
                    if depth <= far and (depth < best_depth or (depth == best_depth and t < best)):
                        best_depth = depth
                        best = t
    p = (v * height + y) * width + x
    triangle_out[p] = best
    coverage_count[p] = count
    bary = wp.vec2(0.0, 0.0)
    if best >= 0:
        tri = triangles[best]
        base = v * num_vertices
        p0 = camera_points[base + tri[0]]
        p1 = camera_points[base + tri[1]]
        p2 = camera_points[base + tri[2]]
        ray_d = wp.vec3d(
            (wp.float64(x) + wp.float64(0.5) - intr[2]) / intr[0],
            -(wp.float64(y) + wp.float64(0.5) - intr[3]) / intr[1],
            wp.float64(-1.0),
        )
        l1 = wp.dot(wp.cross(p2, p0), ray_d)
        l2 = wp.dot(wp.cross(p0, p1), ray_d)
        total = wp.dot(wp.cross(p1 - p0, p2 - p0), ray_d)
        bary = wp.vec2(wp.float32(l1 / total), wp.float32(l2 / total))
        best_depth = wp.float32(wp.dot(p0, wp.cross(p1, p2)) / total)
    depth_out[p] = best_depth
    barycentric_out[p] = bary
