"""numpy reference of kernels/raster.py and kernels/gbuffer.py: a per-triangle, per-pixel rasterizer
with the same snapping, clipping and top-left rule, a z-buffer, and the G-buffer attributes."""
import math

import numpy as np

SUBPIXEL = 256
GUARD = 2**30


def transform(positions, world_to_camera):
    """[N,3] world, [V,4,4] -> [V,N,3] float64 camera space, summed in the kernel's order."""
    x = np.asarray(positions, np.float32).astype(np.float64)
    m = np.asarray(world_to_camera, np.float32).astype(np.float64)
    rows = [m[:, i, 0, None] * x[None, :, 0] + m[:, i, 1, None] * x[None, :, 1] + m[:, i, 2, None] * x[None, :, 2]
            + m[:, i, 3, None] for i in range(3)]  # fmt: skip
    return np.stack(rows, -1)


def snap(value):
    return int(min(max(math.floor(value * 256.0 + 0.5), -GUARD), GUARD))


def project_snapped(p, intr, depth):
    fx, fy, cx, cy = (float(a) for a in intr)
    return snap(cx + fx * float(p[0]) / depth), snap(cy - fy * float(p[1]) / depth)


def clip_point(inside, outside, near, intr):
    da, db = -float(inside[2]), -float(outside[2])
    t = (da - near) / (da - db)
    p = (float(inside[0]) + t * (float(outside[0]) - float(inside[0])),
         float(inside[1]) + t * (float(outside[1]) - float(inside[1])))  # fmt: skip
    return project_snapped(p, intr, near)


def interpolation_matrix(p0, p1, p2):
    """[3,3] float64 rows q, B1, B2: 1/depth = q.r, b_k = B_k.r / q.r for a camera ray r."""
    det = float(np.dot(p0, np.cross(p1, p2)))
    return np.stack([np.cross(p1 - p0, p2 - p0), np.cross(p2, p0), np.cross(p0, p1)]) / det, det


def pixel_rays(intr, width, height):
    """[H,W,3] float64 camera rays ((px-cx)/fx, -(py-cy)/fy, -1) through the pixel centres."""
    fx, fy, cx, cy = (float(a) for a in intr)
    x, y = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return np.stack([(x - cx) / fx, -(y - cy) / fy, -np.ones_like(x)], -1)


def clip_to_near(corners, screen, near, intr):
    """Sutherland-Hodgman against depth >= near: list of fixed-point (x, y) polygon corners."""
    depth = -corners[:, 2]
    poly = []
    for k in range(3):
        kn = (k + 1) % 3
        in_k, in_n = depth[k] >= near, depth[kn] >= near
        if in_k:
            poly.append(screen[k])
        if in_k != in_n:
            poly.append(clip_point(corners[k], corners[kn], near, intr) if in_k else
                        clip_point(corners[kn], corners[k], near, intr))  # fmt: skip
    return poly


def coverage_mask(a, b, c, width, height):
    """Pixels covered by the snapped triangle (a, b, c) under the top-left rule: [H,W] bool."""
    area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    mask = np.zeros((height, width), bool)
    if area == 0:
        return mask
    if area < 0:
        b, c = c, b
    px = (np.arange(width, dtype=np.int64) * SUBPIXEL + SUBPIXEL // 2)[None, :]
    py = (np.arange(height, dtype=np.int64) * SUBPIXEL + SUBPIXEL // 2)[:, None]
    mask[:] = True
    for (ax, ay), (bx, by) in ((b, c), (c, a), (a, b)):
        dx, dy = bx - ax, by - ay
        e = dx * (py - ay) - dy * (px - ax)
        top_left = dy < 0 or (dy == 0 and dx > 0)
        mask &= (e > 0) | ((e == 0) & top_left)
    return mask


def rasterize(positions, triangles, world_to_camera, intrinsics, width, height, near, far, cull_backfaces=False):
    """Returns dict of numpy arrays: triangle [V,H,W] int32 (-1 background), barycentric [V,H,W,2]
    float64, depth [V,H,W] float64 (inf background), count [V,H,W] int32 (sub-triangles covering each
    pixel), interpolation [V,T,3,3] float64 (zeros for dropped triangles)."""
    camera = transform(positions, world_to_camera)
    triangles = np.asarray(triangles, np.int64)
    views, num_triangles = len(camera), len(triangles)
    shape = (views, height, width)
    out = dict(triangle=np.full(shape, -1, np.int32), barycentric=np.zeros((*shape, 2)), depth=np.full(shape, np.inf),
               count=np.zeros(shape, np.int32), interpolation=np.zeros((views, num_triangles, 3, 3)))  # fmt: skip
    for v in range(views):
        intr = intrinsics[v]
        rays = pixel_rays(intr, width, height)
        depth_v = -camera[v, :, 2]
        screen = [project_snapped(camera[v, i], intr, depth_v[i]) if depth_v[i] > 0 else (0, 0)
                  for i in range(len(depth_v))]  # fmt: skip
        for t in range(num_triangles):
            corners = camera[v, triangles[t]]
            d = -corners[:, 2]
            if (d < near).all() or (d > far).all():
                continue
            m, det = interpolation_matrix(*corners)
            if det == 0 or (cull_backfaces and det > 0):
                continue
            out["interpolation"][v, t] = m
            poly = clip_to_near(corners, [screen[i] for i in triangles[t]], near, intr)
            mask = np.zeros((height, width), bool)
            for j in range(1, len(poly) - 1):
                sub = coverage_mask(poly[0], poly[j], poly[j + 1], width, height)
                out["count"][v] += sub
                mask |= sub
            inv_depth = rays @ m[0]
            with np.errstate(divide="ignore"):
                depth = np.where(inv_depth > 0, 1.0 / np.where(inv_depth > 0, inv_depth, 1.0), np.inf)
            # ascending t and a strict test: equal depths keep the smaller triangle id
            win = mask & (inv_depth > 0) & (depth <= far) & (depth < out["depth"][v])
            out["depth"][v][win] = depth[win]
            out["triangle"][v][win] = t
            bary = np.stack([rays @ m[1], rays @ m[2]], -1) / inv_depth[..., None]
            out["barycentric"][v][win] = bary[win]
    return out


def gbuffer(triangle, barycentric, depth, positions, triangles, corner_uvs, corner_normals, material_ids, has_uv,
            camera_centers, world_to_camera, intrinsics, corner_tangents=None):
    """Reference G-buffer from a visibility buffer given as [V,H,W] / [V,H,W,2] arrays. corner_uvs
    [T,3,2], corner_normals [T,3,3], material_ids [T], has_uv [T] bool, camera_centers [V,3].
    uv derivatives by the quotient rule on b_k = L_k / sum L, L = adj([P0 P1 P2]) r (camera space).
    corner_tangents [T,3,4] or None: adds "tangent" [V,H,W,4] (interpolated, orthogonal to the
    normal, unit, flipped with it; w = sign, 0 where none).
    Returns dict of float64 arrays shaped [V,H,W,C] (material [V,H,W] int32)."""
    views, height, width = triangle.shape
    positions = np.asarray(positions, np.float64)
    triangles = np.asarray(triangles, np.int64)
    out = dict(material=np.full((views, height, width), -1, np.int32), position=np.zeros((views, height, width, 3)),
               normal=np.zeros((views, height, width, 3)), uv=np.zeros((views, height, width, 2)),
               uv_dx=np.zeros((views, height, width, 2)), uv_dy=np.zeros((views, height, width, 2)),
               depth=np.asarray(depth, np.float64).copy())  # fmt: skip
    if corner_tangents is not None:
        out["tangent"] = np.zeros((views, height, width, 4))
    camera = transform(positions, world_to_camera)
    for v in range(views):
        fx, fy, cx, cy = (float(a) for a in intrinsics[v])
        rays = pixel_rays(intrinsics[v], width, height)
        for y, x in zip(*np.nonzero(triangle[v] >= 0)):
            t = triangle[v, y, x]
            b1, b2 = barycentric[v, y, x]
            b = np.array([1.0 - b1 - b2, b1, b2])
            pos = b @ positions[triangles[t]]
            n = b @ np.asarray(corner_normals[t], np.float64)
            if np.linalg.norm(n) == 0:
                w = positions[triangles[t]]
                n = np.cross(w[1] - w[0], w[2] - w[0])
            n = n / np.linalg.norm(n)
            flip = np.dot(n, camera_centers[v] - pos) < 0
            if flip:
                n = -n
            if corner_tangents is not None and has_uv[t]:
                tw = b @ np.asarray(corner_tangents[t], np.float64)
                tan = tw[:3] - n * np.dot(n, tw[:3])
                sign = 0.0 if abs(tw[3]) <= 1e-6 else np.sign(tw[3])
                if np.linalg.norm(tan) > 1e-12 and sign != 0:
                    out["tangent"][v, y, x] = [*(tan / np.linalg.norm(tan)), -sign if flip else sign]
            out["material"][v, y, x] = material_ids[t]
            out["position"][v, y, x] = pos
            out["normal"][v, y, x] = n
            if not has_uv[t]:
                continue
            p0, p1, p2 = camera[v, triangles[t]]
            adj = np.stack([np.cross(p1, p2), np.cross(p2, p0), np.cross(p0, p1)])
            r = rays[y, x]
            lam = adj @ r
            s = lam.sum()
            uvs = np.asarray(corner_uvs[t], np.float64)
            uv = b @ uvs
            out["uv"][v, y, x] = uv
            for key, dr in (("uv_dx", np.array([1.0 / fx, 0, 0])), ("uv_dy", np.array([0, -1.0 / fy, 0]))):
                dlam = adj @ dr
                db = (dlam * s - lam * dlam.sum()) / (s * s)
                out[key][v, y, x] = db @ uvs
    return out
