"""G-buffer kernel: per-pixel surface attributes (uv and its analytic screen derivatives, world
position, camera-facing shading normal, tangent frame where normal maps need one, material) from a
visibility buffer, one launch for all views."""
import warp as wp

wp.set_module_options({"enable_backward": False})

from .sampling import TextureSet, sample_trilinear  # noqa: E402


@wp.kernel(enable_backward=False)
def build_gbuffer(
    vis_triangle: wp.array(dtype=wp.int32),  # [V*H*W] -1 background
    vis_barycentric: wp.array(dtype=wp.vec2),  # [V*H*W] (b1, b2)
    vis_depth: wp.array(dtype=wp.float32),  # [V*H*W]
    positions: wp.array(dtype=wp.vec3),  # [N] world
    triangles: wp.array(dtype=wp.vec3i),  # [T]
    corner_uvs: wp.array(dtype=wp.vec2),  # [3T]
    corner_normals: wp.array(dtype=wp.vec3),  # [3T]
    material_ids: wp.array(dtype=wp.int32),  # [T]
    has_uv: wp.array(dtype=wp.int32),  # [T]
    corner_tangents: wp.array(dtype=wp.vec4),  # [3T] xyz + bitangent sign w (0: none), or [1] if has_tangents == 0
    has_tangents: int,  # 0: no normal maps in the scene, no tangent work (out_tangent may be [1])
    camera_centers: wp.array(dtype=wp.vec3),  # [V] world
    world_to_camera: wp.array(dtype=wp.mat44),  # [V]
    intrinsics: wp.array(dtype=wp.vec4),  # [V] fx, fy, cx, cy
    height: int,
    width: int,
    out_triangle: wp.array(dtype=wp.int32),  # [V*H*W]
    out_material: wp.array(dtype=wp.int32),
    out_position: wp.array(dtype=wp.vec3),
    out_normal: wp.array(dtype=wp.vec3),
    out_uv: wp.array(dtype=wp.vec2),
    out_uv_dx: wp.array(dtype=wp.vec2),
    out_uv_dy: wp.array(dtype=wp.vec2),
    out_depth: wp.array(dtype=wp.float32),
    out_tangent: wp.array(dtype=wp.vec4),  # [V*H*W] unit, orthogonal to out_normal, flipped with it; w 0 = none
):
    p = wp.tid()
    t = vis_triangle[p]
    out_triangle[p] = t
    out_depth[p] = vis_depth[p]
    if t < 0:
        out_material[p] = -1
        out_position[p] = wp.vec3(0.0)
        out_normal[p] = wp.vec3(0.0)
        out_uv[p] = wp.vec2(0.0)
        out_uv_dx[p] = wp.vec2(0.0)
        out_uv_dy[p] = wp.vec2(0.0)
        if has_tangents != 0:
            out_tangent[p] = wp.vec4(0.0)
        return
    v = p // (height * width)
    rem = p - v * height * width
    y = rem // width
    x = rem - y * width

    bc = vis_barycentric[p]
    b0 = 1.0 - bc[0] - bc[1]
    tri = triangles[t]
    w0 = positions[tri[0]]
    w1 = positions[tri[1]]
    w2 = positions[tri[2]]
    position = b0 * w0 + bc[0] * w1 + bc[1] * w2
    out_position[p] = position
    out_material[p] = material_ids[t]

    n = b0 * corner_normals[3 * t] + bc[0] * corner_normals[3 * t + 1] + bc[1] * corner_normals[3 * t + 2]
    if wp.length(n) > 0.0:
        n = wp.normalize(n)
    else:
        # opposite corner normals can cancel: fall back to the geometric normal
        n = wp.normalize(wp.cross(w1 - w0, w2 - w0))
    flip = wp.dot(n, camera_centers[v] - position) < 0.0
    if flip:
        n = -n
    out_normal[p] = n
    if has_tangents != 0:
        # Gram-Schmidt against the interpolated normal; on a back face the whole frame flips
        # (T, B and N, as the glTF sample viewer does), which with B = cross(N, T) * w means -w.
        tw = b0 * corner_tangents[3 * t] + bc[0] * corner_tangents[3 * t + 1] + bc[1] * corner_tangents[3 * t + 2]
        tan = wp.vec3(tw[0], tw[1], tw[2])
        tan = tan - n * wp.dot(n, tan)
        sign = float(0.0)
        if tw[3] > 1.0e-6:
            sign = 1.0
        elif tw[3] < -1.0e-6:
            sign = -1.0
        if has_uv[t] == 0 or sign == 0.0 or wp.length(tan) <= 1.0e-12:
            sign = 0.0
            tan = wp.vec3(0.0)
        else:
            tan = wp.normalize(tan)
        if flip:
            sign = -sign
        out_tangent[p] = wp.vec4(tan[0], tan[1], tan[2], sign)

    uv = wp.vec2(0.0)
    uv_dx = wp.vec2(0.0)
    uv_dy = wp.vec2(0.0)
    if has_uv[t] != 0:
        uv0 = corner_uvs[3 * t]
        uv1 = corner_uvs[3 * t + 1]
        uv2 = corner_uvs[3 * t + 2]
        uv = b0 * uv0 + bc[0] * uv1 + bc[1] * uv2
        # Ray X(px, py) = depth * r, r = ((px-cx)/fx, -(py-cy)/fy, -1), hits the plane n.X = n.P0 at
        # depth = n.P0 / n.r, so dX = depth * (dr - (n.dr / n.r) r). Barycentrics are linear in X
        # with the dual edge vectors g1, g2 (g_i . e_j = delta_ij), relative to P0 for precision.
        m = world_to_camera[v]
        q0 = wp.transform_point(m, w0)
        e1 = wp.transform_point(m, w1) - q0
        e2 = wp.transform_point(m, w2) - q0
        normal = wp.cross(e1, e2)
        intr = intrinsics[v]
        ray = wp.vec3((float(x) + 0.5 - intr[2]) / intr[0], -(float(y) + 0.5 - intr[3]) / intr[1], -1.0)
        n_ray = wp.dot(normal, ray)
        nn = wp.dot(normal, normal)
        if n_ray != 0.0 and nn > 0.0:
            depth = wp.dot(normal, q0) / n_ray
            g1 = wp.cross(e2, normal) / nn
            g2 = wp.cross(normal, e1) / nn
            dr_x = wp.vec3(1.0 / intr[0], 0.0, 0.0)
            dr_y = wp.vec3(0.0, -1.0 / intr[1], 0.0)
            dx_camera = depth * (dr_x - (wp.dot(normal, dr_x) / n_ray) * ray)
            dy_camera = depth * (dr_y - (wp.dot(normal, dr_y) / n_ray) * ray)
            uv_dx = wp.dot(dx_camera, g1) * (uv1 - uv0) + wp.dot(dx_camera, g2) * (uv2 - uv0)
            uv_dy = wp.dot(dy_camera, g1) * (uv1 - uv0) + wp.dot(dy_camera, g2) * (uv2 - uv0)
    out_uv[p] = uv
    out_uv_dx[p] = uv_dx
    out_uv_dy[p] = uv_dy


@wp.func
def perturb_normal(n: wp.vec3, tangent: wp.vec4, texel: wp.vec3) -> wp.vec3:
    """The normal-mapped normal: the tangent-space normal 2 * texel - 1 taken to world space by
    the frame (T, B, N), B = cross(N, T) * w (glTF; the G-buffer's tangent is orthogonal to N and
    already flipped with it on back faces). A tangent with w = 0 (no UVs there) leaves n as is."""
    if tangent[3] == 0.0:
        return n
    t = wp.vec3(tangent[0], tangent[1], tangent[2])
    b = wp.cross(n, t) * tangent[3]
    m = t * (2.0 * texel[0] - 1.0) + b * (2.0 * texel[1] - 1.0) + n * (2.0 * texel[2] - 1.0)
    length = wp.length(m)
    if length > 1.0e-8:
        return m / length
    return n


@wp.kernel(enable_backward=False)
def apply_normal_map(
    material: wp.array(dtype=wp.int32),  # [V*H*W] -1 background
    tangent: wp.array(dtype=wp.vec4),  # [V*H*W] from build_gbuffer (w 0: no frame)
    uv: wp.array(dtype=wp.vec2),
    uv_dx: wp.array(dtype=wp.vec2),
    uv_dy: wp.array(dtype=wp.vec2),
    normal_map: TextureSet,  # channels 3, tangent-space normals stored 0..1
    normal: wp.array(dtype=wp.vec3),  # [V*H*W] in: the interpolated normal; out: normal-mapped
):
    """The G-buffer's normal, normal-mapped where the material has a normal map: done once per
    camera batch (the map is fixed), as a deferred engine writes mapped normals into its G-buffer,
    so the shading kernel, run twice per optimizer step, does no tangent work at all."""
    p = wp.tid()
    m = material[p]
    if m < 0:
        return
    if normal_map.levels[m] == 0:
        return
    texel = sample_trilinear(normal_map, m, uv[p], uv_dx[p], uv_dy[p])
    normal[p] = perturb_normal(normal[p], tangent[p], texel)
