"""Per-view deformation grids (paper Sec. 3.4): warp each target onto the rendering, the
finite-difference grid gradient at screen resolution, its downsampling to the grid, and the
Laplacian smoothness term with its analytic gradient. Every kernel covers all views in one launch.

Conventions (shared by every kernel and func here and by warptex/reference/deformation.py):
- Per-pixel arrays are flat [P = V*H*W], p = (v*H + y)*W + x, pixel centres at (x+0.5, y+0.5).
  The target has the render's resolution.
- Grids are flat [V*g*g] wp.vec2, node (i, j) of view v at (v*g + i)*g + j, i = row, j = column.
  Each node holds the offset (dx, dy) in TARGET PIXELS (x right, y down). g >= 1 (g = 1 is one
  translation per view).
- Node placement 'align corners': node j sits on the centre of pixel column j*(W-1)/(g-1), node i on
  pixel row i*(H-1)/(g-1), so the corner nodes sit on the corner pixel centres. Pixel x has grid
  coordinate gx = x*(g-1)/(W-1) (0 when W = 1); the offset at a pixel is the bilinear interpolation
  of the 4 surrounding nodes (pixel centres never leave [0, g-1], so no extrapolation exists).
- Warp: W(I_tgt, G)_p = I_tgt(p + G(p)). The target is sampled bilinearly at continuous pixel
  coordinate (x + dx, y + dy) in texel-centre units; colour uses clamp-to-edge addressing, the mask
  uses zero (border) addressing, so a sample fades to mask 0 within one pixel outside the image.
  Sign: if the content moved by +u (target(q) = render(q - u)), the aligning grid is G = +u.
"""
import warp as wp

from .colour import CLIP_LOW, view_colour
from .robust import robust_loss, weighted_sq_norm_grad

wp.set_module_options({"enable_backward": False})


@wp.func
def grid_coordinate(pixel: int, size: int, g: int) -> float:
    """Continuous grid coordinate (node units) of pixel index `pixel` along an axis of `size` pixels."""
    if size <= 1:
        return 0.0
    return float(pixel) * float(g - 1) / float(size - 1)


@wp.func
def lower_node(coordinate: float, g: int) -> int:
    # Clamped so the pixel centre on the last node still has a valid pair (g-1, g-1) with weight 0
    # on the second; the gather in grid_downsample relies on the same rule to stay the transpose.
    return wp.clamp(int(wp.floor(coordinate)), 0, g - 1)


@wp.func
def node_weight_1d(coordinate: float, node: int, g: int) -> float:
    """1D bilinear weight of `node` for a pixel at grid coordinate `coordinate` (exact transpose)."""
    n0 = lower_node(coordinate, g)
    n1 = wp.min(n0 + 1, g - 1)
    f = coordinate - float(n0)
    w = 0.0
    if n0 == node:
        w += 1.0 - f
    if n1 == node:
        w += f
    return w


@wp.func
def upsample_grid(grids: wp.array(dtype=wp.vec2), view: int, g: int, height: int, width: int, x: int, y: int) -> wp.vec2:
    """Offset (dx, dy) in target pixels at the centre of integer pixel (x, y) of `view`, bilinear in
    the view's g x g nodes of `grids` [V*g*g]."""
    gx = grid_coordinate(x, width, g)
    gy = grid_coordinate(y, height, g)
    j0 = lower_node(gx, g)
    i0 = lower_node(gy, g)
    j1 = wp.min(j0 + 1, g - 1)
    i1 = wp.min(i0 + 1, g - 1)
    fx = gx - float(j0)
    fy = gy - float(i0)
    base = view * g * g
    top = grids[base + i0 * g + j0] * (1.0 - fx) + grids[base + i0 * g + j1] * fx
    bottom = grids[base + i1 * g + j0] * (1.0 - fx) + grids[base + i1 * g + j1] * fx
    return top * (1.0 - fy) + bottom * fy


@wp.func
def clamped_corners(view: int, height: int, width: int, sx: float, sy: float) -> wp.vec4i:
    """Flat indices (top-left, top-right, bottom-left, bottom-right) of the 4 pixels around the
    continuous pixel coordinate (sx, sy) of `view`, clamped to the image (texel centres at
    integers); the bilinear weights are the fractional parts of sx and sy."""
    x0f = wp.floor(sx)
    y0f = wp.floor(sy)
    x0 = wp.clamp(int(x0f), 0, width - 1)
    x1 = wp.clamp(int(x0f) + 1, 0, width - 1)
    row0 = (view * height + wp.clamp(int(y0f), 0, height - 1)) * width
    row1 = (view * height + wp.clamp(int(y0f) + 1, 0, height - 1)) * width
    return wp.vec4i(row0 + x0, row0 + x1, row1 + x0, row1 + x1)


@wp.func
def catmull_rom(t: float) -> wp.vec4:
    """The Catmull-Rom weights of the taps at -1, 0, 1, 2 for a point t in [0, 1) past tap 0."""
    t2 = t * t
    t3 = t2 * t
    return wp.vec4(0.5 * (-t3 + 2.0 * t2 - t), 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                   0.5 * (-3.0 * t3 + 4.0 * t2 + t), 0.5 * (t3 - t2))


@wp.func
def sample_target_rgb(target_rgb: wp.array(dtype=wp.vec3), view: int, height: int, width: int, sx: float, sy: float) -> wp.vec3:
    """Catmull-Rom (bicubic, 4 x 4 taps), clamp-to-edge sample of the target at continuous pixel
    coordinate (sx, sy), texel centres at integers (i.e. sx = x + dx for pixel x shifted by dx).

    Not bilinear as the paper's grid_sample: a bilinear sample half a pixel off averages two
    pixels, so every sub-pixel warp blurred the target the texture is fitted to, and the blur cost
    about as much as the alignment gained at 1-2 px (quick size, multiphase, train PSNR, session
    16: the standard corruption bundled / Spot / Suzanne 30.03 / 31.76 / 45.41 -> 31.19 / 32.74 /
    46.12, elastic 2 px bundled 28.12 -> 29.32). At whole-pixel offsets it returns the pixel
    exactly, so aligned targets are untouched."""
    x0f = wp.floor(sx)
    y0f = wp.floor(sy)
    wx = catmull_rom(sx - x0f)
    wy = catmull_rom(sy - y0f)
    x0 = int(x0f)
    out = wp.vec3(0.0, 0.0, 0.0)
    for j in range(4):
        row = (view * height + wp.clamp(int(y0f) - 1 + j, 0, height - 1)) * width
        acc = wp.vec3(0.0, 0.0, 0.0)
        for i in range(4):
            acc = acc + target_rgb[row + wp.clamp(x0 - 1 + i, 0, width - 1)] * wx[i]
        out = out + acc * wy[j]
    return out


@wp.func
def mask_texel(target_mask: wp.array(dtype=float), view: int, height: int, width: int, x: int, y: int) -> float:
    if x < 0 or x >= width or y < 0 or y >= height:
        return 0.0
    return target_mask[(view * height + y) * width + x]


@wp.func
def sample_target_mask(target_mask: wp.array(dtype=float), view: int, height: int, width: int, sx: float, sy: float) -> float:
    """Bilinear sample of the mask with zero addressing: outside the image counts as invalid, and
    the fall-off is continuous so the FD weight in grid_pixel_gradient never jumps."""
    x0f = wp.floor(sx)
    y0f = wp.floor(sy)
    fx = sx - x0f
    fy = sy - y0f
    x0 = int(x0f)
    y0 = int(y0f)
    top = mask_texel(target_mask, view, height, width, x0, y0) * (1.0 - fx) + mask_texel(target_mask, view, height, width, x0 + 1, y0) * fx
    bottom = mask_texel(target_mask, view, height, width, x0, y0 + 1) * (1.0 - fx) + mask_texel(target_mask, view, height, width, x0 + 1, y0 + 1) * fx
    return top * (1.0 - fy) + bottom * fy


@wp.func
def fd_sample_confidence(target_mask: wp.array(dtype=float), view: int, height: int, width: int, sx: float, sy: float,
                         delta: float) -> float:
    """The smallest target mask of the four finite-difference samples at +-delta around (sx, sy):
    the confidence weight of both grid kernels (see grid_pixel_gradient for why a minimum)."""
    return wp.min(
        wp.min(sample_target_mask(target_mask, view, height, width, sx + delta, sy), sample_target_mask(target_mask, view, height, width, sx - delta, sy)),
        wp.min(sample_target_mask(target_mask, view, height, width, sx, sy + delta), sample_target_mask(target_mask, view, height, width, sx, sy - delta)),
    )


@wp.func
def warped_position(grids: wp.array(dtype=wp.vec2), p: int, g: int, height: int, width: int) -> wp.vec2:
    """Where pixel p samples its target: its centre plus the upsampled grid offset (target px)."""
    x = p % width
    y = (p / width) % height
    o = upsample_grid(grids, p / (width * height), g, height, width, x, y)
    return wp.vec2(float(x) + o[0], float(y) + o[1])


@wp.kernel(enable_backward=False)
def warp_targets(
    target_rgb: wp.array(dtype=wp.vec3),  # [P] linear RGB
    target_mask: wp.array(dtype=float),  # [P] 1 = valid target pixel, 0 = invalid
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] offsets in target pixels
    g: int,
    height: int,
    width: int,
    coverage: wp.array(dtype=float),  # [P] the rendering's coverage (the weight's other factor)
    transforms: wp.array(dtype=float),  # [V*12] per-view colour maps (kernels/colour.py), read if use_colour
    use_colour: int,
    clip_high: float,  # a sampled channel at or above this is clipped high (CLIP_LOW: low)
    warped_rgb: wp.array(dtype=wp.vec3),  # [P] out: C_v(I_tgt(p + G(p))), C_v the view's colour map or identity
    warped_weight: wp.array(dtype=float),  # [P] out: the mask sampled at the same point (0 outside the image) * coverage
    clipped: wp.array(dtype=wp.uint8),  # [P] out: bit c: channel c of I_tgt(p + G(p)) clipped low, bit 3 + c: high
):
    """dim = P. The texture loss weights each pixel by warped_weight. The colour map and the
    coverage are applied here rather than in passes of their own: the warp reruns after every
    grid step, and the two extra passes cost 155 ms of a paper workload on an H100. The clipped
    channels are flagged before the colour map, where the image's range ends (kernels/colour.py
    censored_error)."""
    p = wp.tid()
    view = p / (width * height)
    q = warped_position(grids, p, g, height, width)
    sx = q[0]
    sy = q[1]
    rgb = sample_target_rgb(target_rgb, view, height, width, sx, sy)
    bits = int(0)
    for c in range(3):
        if rgb[c] <= CLIP_LOW:
            bits = bits | (1 << c)
        elif rgb[c] >= clip_high:
            bits = bits | (8 << c)
    clipped[p] = wp.uint8(bits)
    if use_colour != 0:
        rgb = view_colour(transforms, view, rgb, 1)
    warped_rgb[p] = rgb
    warped_weight[p] = sample_target_mask(target_mask, view, height, width, sx, sy) * coverage[p]


@wp.kernel(enable_backward=False)
def move_field(
    field: wp.array(dtype=float),  # [P] a per-pixel scalar field (the uncertainty's log-variance)
    linear: wp.array(dtype=wp.mat22),  # [V] with `offset`: where the content now at pixel q was,
    offset: wp.array(dtype=wp.vec2),  # [V]   linear q + offset (pixel indices, x right, y down)
    height: int,
    width: int,
    out: wp.array(dtype=float),  # [P] out: field(linear q + offset), bilinear, clamp to edge
):
    """dim = P. Carries each view's field with its rendering when its camera is reframed."""
    p = wp.tid()
    view = p / (width * height)
    q = wp.vec2(float(p % width), float((p / width) % height))
    source = wp.mul(linear[view], q) + offset[view]
    sx = source[0]
    sy = source[1]
    c = clamped_corners(view, height, width, sx, sy)
    fx = sx - wp.floor(sx)
    fy = sy - wp.floor(sy)
    top = field[c[0]] * (1.0 - fx) + field[c[1]] * fx
    bottom = field[c[2]] * (1.0 - fx) + field[c[3]] * fx
    out[p] = top * (1.0 - fy) + bottom * fy


@wp.func
def shifted_loss(
    rendered: wp.vec3,
    target_rgb: wp.array(dtype=wp.vec3),
    view: int,
    height: int,
    width: int,
    sx: float,
    sy: float,
    s: float,
    weights: wp.vec3,
    ycocg: int,
    use_uncertainty: int,
    eps_stab: float,
) -> float:
    e = rendered - sample_target_rgb(target_rgb, view, height, width, sx, sy)
    return robust_loss(e, s, weights, ycocg, use_uncertainty, eps_stab)


@wp.kernel(enable_backward=False)
def grid_pixel_gradient(
    image: wp.array(dtype=wp.vec4),  # [P] rendering: linear rgb, coverage in .w (0..1)
    target_rgb: wp.array(dtype=wp.vec3),  # [P] unwarped target
    target_mask: wp.array(dtype=float),  # [P] 1 = valid
    log_variance: wp.array(dtype=float),  # [P] s = log sigma^2
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] offsets in target pixels
    g: int,
    height: int,
    width: int,
    weights: wp.vec3,  # colour weights of ||Phi(e)||_w^2
    ycocg: int,  # 1: Phi = RGB -> YCoCg
    use_uncertainty: int,  # 0: plain L2
    eps_stab: float,
    delta: float,  # FD step in target pixels (0.5 by default)
    pixel_gradient: wp.array(dtype=wp.vec2),  # [P] out: dL_p/d(offset), loss units per target pixel
):
    """dim = P. Central differences of the robust loss L_p w.r.t. the offset at pixel p:
    (L(o + delta e_x) - L(o - delta e_x)) / (2 delta), same in y, times coverage_p * m_p, with m_p
    the smallest target mask of the four FD samples. 0 where coverage is 0.

    The mask is a confidence weight, not a factor of the loss: a loss multiplied by the sampled mask
    would fall when the sample slides off the valid area (the data term is >= 0, and with
    uncertainty the whole loss can be negative), rewarding the grid for looking at invalid target
    pixels. Weighting by the minimum instead leaves the exact FD gradient wherever all four samples
    are valid and fades it continuously to 0 as any of them touches invalid pixels."""
    p = wp.tid()
    coverage = image[p][3]
    if coverage <= 0.0:
        pixel_gradient[p] = wp.vec2(0.0, 0.0)
        return
    view = p / (width * height)
    q = warped_position(grids, p, g, height, width)
    sx = q[0]
    sy = q[1]
    m = fd_sample_confidence(target_mask, view, height, width, sx, sy, delta)
    weight = coverage * m
    if weight <= 0.0:
        pixel_gradient[p] = wp.vec2(0.0, 0.0)
        return
    px = image[p]
    rendered = wp.vec3(px[0], px[1], px[2])
    s = log_variance[p]
    lxp = shifted_loss(rendered, target_rgb, view, height, width, sx + delta, sy, s, weights, ycocg, use_uncertainty, eps_stab)
    lxm = shifted_loss(rendered, target_rgb, view, height, width, sx - delta, sy, s, weights, ycocg, use_uncertainty, eps_stab)
    lyp = shifted_loss(rendered, target_rgb, view, height, width, sx, sy + delta, s, weights, ycocg, use_uncertainty, eps_stab)
    lym = shifted_loss(rendered, target_rgb, view, height, width, sx, sy - delta, s, weights, ycocg, use_uncertainty, eps_stab)
    scale = weight / (2.0 * delta)
    pixel_gradient[p] = wp.vec2((lxp - lxm) * scale, (lyp - lym) * scale)


@wp.func
def support_range(node: int, size: int, g: int) -> wp.vec2i:
    """Inclusive pixel range [lo, hi] that can have a nonzero bilinear weight on `node`; one pixel
    of slack each side, the exact weights decide."""
    if g <= 1 or size <= 1:
        return wp.vec2i(0, size - 1)
    step = float(size - 1) / float(g - 1)
    lo = wp.max(int(wp.floor(float(node - 1) * step)), 0)
    hi = wp.min(int(wp.ceil(float(node + 1) * step)), size - 1)
    return wp.vec2i(lo, hi)


@wp.kernel(enable_backward=False)
def grid_downsample(
    pixel_gradient: wp.array(dtype=wp.vec2),  # [P] from grid_pixel_gradient
    g: int,
    height: int,
    width: int,
    mean: int,  # 1: divide by the node's weight sum (mip-style average), 0: plain transpose (sum)
    grid_gradient: wp.array(dtype=wp.vec2),  # [V*g*g] out (overwritten)
    node_weight: wp.array(dtype=float),  # [V*g*g] out: sum over all pixels of the node's bilinear weight
):
    """dim = V*g*g. The transpose of upsample_grid: node n receives sum_p w_n(p) grad_p over all
    pixels of its view (background pixels carry 0), with w_n(p) the bilinear weight upsample_grid
    gives node n at pixel p. With mean = 1 it is divided by node_weight = sum_p w_n(p) (> 0 for every
    node when the image has at least g-1 pixels per axis), which keeps the units of the pixel
    gradient (loss per pixel per target-pixel offset): the optimizer should use mean = 1, so lr and
    the smoothness weight do not depend on the render resolution.

    A gather (one thread per node, looping over its support) rather than a per-pixel atomic
    scatter: neighbouring pixels all hit the same few nodes, so atomics serialize (36 views x
    1024^2 on an H100: gather 0.72 ms at g = 64, 4.9 ms at g = 16; atomic scatter 14 ms, 130 ms),
    and the gather is deterministic and normalizes in the same launch."""
    n = wp.tid()
    j = n % g
    i = (n / g) % g
    view = n / (g * g)
    xr = support_range(j, width, g)
    yr = support_range(i, height, g)
    total = wp.vec2(0.0, 0.0)
    wsum = float(0.0)
    for y in range(yr[0], yr[1] + 1):
        wy = node_weight_1d(grid_coordinate(y, height, g), i, g)
        if wy > 0.0:
            row = (view * height + y) * width
            row_total = wp.vec2(0.0, 0.0)
            row_w = float(0.0)
            for x in range(xr[0], xr[1] + 1):
                wx = node_weight_1d(grid_coordinate(x, width, g), j, g)
                row_total += pixel_gradient[row + x] * wx
                row_w += wx
            total += row_total * wy
            wsum += row_w * wy
    node_weight[n] = wsum
    if mean != 0 and wsum > 0.0:
        total = total / wsum
    grid_gradient[n] = total


@wp.func
def node_laplacian(grids: wp.array(dtype=wp.vec2), view: int, g: int, i: int, j: int) -> wp.vec2:
    """4-neighbour Laplacian with replicate (Neumann) boundary: a missing neighbour equals the node
    itself, so it adds 0 and a constant or linear-along-the-edge field stays unpenalized."""
    base = view * g * g
    c = grids[base + i * g + j]
    lap = wp.vec2(0.0, 0.0)
    if i > 0:
        lap += grids[base + (i - 1) * g + j] - c
    if i < g - 1:
        lap += grids[base + (i + 1) * g + j] - c
    if j > 0:
        lap += grids[base + i * g + j - 1] - c
    if j < g - 1:
        lap += grids[base + i * g + j + 1] - c
    return lap


@wp.func
def laplacian_smoothness_gradient(grids: wp.array(dtype=wp.vec2), view: int, g: int, i: int, j: int) -> wp.vec2:
    """(L^T L G)_ij = (L (L G))_ij, from the 13-node stencil around (i, j)."""
    lc = node_laplacian(grids, view, g, i, j)
    acc = wp.vec2(0.0, 0.0)
    if i > 0:
        acc += node_laplacian(grids, view, g, i - 1, j) - lc
    if i < g - 1:
        acc += node_laplacian(grids, view, g, i + 1, j) - lc
    if j > 0:
        acc += node_laplacian(grids, view, g, i, j - 1) - lc
    if j < g - 1:
        acc += node_laplacian(grids, view, g, i, j + 1) - lc
    return acc


@wp.kernel(enable_backward=False)
def laplacian_smoothness(
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] offsets in target pixels
    g: int,
    lam: float,  # lambda_reg, loss units per px^2
    want_loss: int,  # 1: also sum the loss (V*g*g atomics on V addresses: tests and diagnostics)
    grid_gradient: wp.array(dtype=wp.vec2),  # [V*g*g] in/out: += 2 lam L^T L G
    loss: wp.array(dtype=float),  # [V] in/out: += lam * sum_nodes ||Lap G||^2 (caller zeroes it)
):
    """dim = V*g*g, one thread per node (a thread per grid row, to keep the loss atomics few,
    took 0.5 ms for 36 grids of 64^2 on an H100; the optimizer needs only the gradient).

    L_smooth(G_v) = lam * sum_n ||(L G_v)_n||^2, L the replicate-boundary Laplacian of
    node_laplacian. L is symmetric (L[n, m] = 1 for each existing neighbour pair, L[n, n] = minus
    the number of existing neighbours), so the exact gradient 2 lam L^T L G is 2 lam L (L G)."""
    n = wp.tid()
    j = n % g
    i = (n // g) % g
    view = n // (g * g)
    grid_gradient[n] = grid_gradient[n] + laplacian_smoothness_gradient(grids, view, g, i, j) * (2.0 * lam)
    if want_loss != 0:
        lc = node_laplacian(grids, view, g, i, j)
        wp.atomic_add(loss, view, lam * wp.dot(lc, lc))


vec10 = wp.types.vector(length=10, dtype=float)
"""The Gauss-Newton sums of one pixel or node: b = J^T M e (2), (H_xx, H_yy), (H_xy, e^T M e),
(J_x^T M t, J_y^T M t), (t^T M t, t^T M e), in that order."""


@wp.func
def pixel_normal_equations(
    p: int,
    image: wp.array(dtype=wp.vec4),
    target_rgb: wp.array(dtype=wp.vec3),
    target_mask: wp.array(dtype=float),
    log_variance: wp.array(dtype=float),
    grids: wp.array(dtype=wp.vec2),
    g: int,
    height: int,
    width: int,
    weights: wp.vec3,
    ycocg: int,
    use_uncertainty: int,
    eps_stab: float,
    delta: float,
    transforms: wp.array(dtype=float),
    use_colour: int,
) -> vec10:
    """The normal equations of pixel p (see grid_pixel_normal_equations); 0 without weight."""
    out = vec10()
    coverage = image[p][3]
    if coverage <= 0.0:
        return out
    view = p / (width * height)
    q = warped_position(grids, p, g, height, width)
    sx = q[0]
    sy = q[1]
    m = fd_sample_confidence(target_mask, view, height, width, sx, sy, delta)
    weight = coverage * m
    if weight <= 0.0:
        return out
    px = image[p]
    e = wp.vec3(px[0], px[1], px[2]) - sample_target_rgb(target_rgb, view, height, width, sx, sy)
    jx = (sample_target_rgb(target_rgb, view, height, width, sx + delta, sy) - sample_target_rgb(target_rgb, view, height, width, sx - delta, sy)) / (2.0 * delta)
    jy = (sample_target_rgb(target_rgb, view, height, width, sx, sy + delta) - sample_target_rgb(target_rgb, view, height, width, sx, sy - delta)) / (2.0 * delta)
    if use_colour != 0:
        e = wp.vec3(px[0], px[1], px[2]) - view_colour(transforms, view, wp.vec3(px[0], px[1], px[2]) - e, 1)
        jx = view_colour(transforms, view, jx, 0)
        jy = view_colour(transforms, view, jy, 0)
    scale = weight
    if use_uncertainty != 0:
        scale = weight / (2.0 * wp.exp(log_variance[p]) + eps_stab)
    # M x = Phi^T W Phi x: weighted_sq_norm_grad(x) / 2, so x^T M y = dot(x, weighted_sq_norm_grad(y)) / 2.
    me = weighted_sq_norm_grad(e, weights, ycocg) * 0.5
    mjx = weighted_sq_norm_grad(jx, weights, ycocg) * 0.5
    mjy = weighted_sq_norm_grad(jy, weights, ycocg) * 0.5
    # The gain direction: the target itself (rendering = a * target + shift), so that a node's
    # brightness difference is explained by a gain, not by a shift along a shading gradient.
    t = wp.vec3(px[0], px[1], px[2]) - e
    mt = weighted_sq_norm_grad(t, weights, ycocg) * 0.5
    out = vec10(wp.dot(jx, me), wp.dot(jy, me), wp.dot(jx, mjx), wp.dot(jy, mjy), wp.dot(jx, mjy), wp.dot(e, me),
                wp.dot(jx, mt), wp.dot(jy, mt), wp.dot(t, mt), wp.dot(e, mt))
    return out * scale


@wp.kernel(enable_backward=False)
def grid_pixel_normal_equations(
    image: wp.array(dtype=wp.vec4),  # [P] rendering: linear rgb, coverage in .w (0..1)
    target_rgb: wp.array(dtype=wp.vec3),  # [P] unwarped target
    target_mask: wp.array(dtype=float),  # [P] 1 = valid
    log_variance: wp.array(dtype=float),  # [P] s = log sigma^2
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] offsets in target pixels
    g: int,
    height: int,
    width: int,
    weights: wp.vec3,  # colour weights of ||Phi(e)||_w^2
    ycocg: int,
    use_uncertainty: int,
    eps_stab: float,
    delta: float,  # FD baseline of the target's Jacobian, target pixels
    transforms: wp.array(dtype=float),  # [V*12] per-view colour maps of the target (kernels/colour.py)
    use_colour: int,  # 1: the target is compared after its view's colour map
    pixel_gradient: wp.array(dtype=wp.vec2),  # [P] out: b = J^T M e (the descent direction's numerator)
    pixel_hessian: wp.array(dtype=wp.vec2),  # [P] out: (J^T M J)_xx, (J^T M J)_yy
    pixel_cross: wp.array(dtype=wp.vec2),  # [P] out: ((J^T M J)_xy, e^T M e)
    pixel_gain: wp.array(dtype=wp.vec2),  # [P] out: (J_x^T M t, J_y^T M t), t the compared target
    pixel_gain_energy: wp.array(dtype=wp.vec2),  # [P] out: (t^T M t, t^T M e)
):
    """dim = P. The Gauss-Newton normal equations of the robust loss in the offset at pixel p.
    The optimizer does not store them per pixel (grid_row_normal_equations reduces them as it
    goes); this kernel holds `pixel_normal_equations` to its reference in the tests.

    With e = I - t(q) at the warped position q and J = dt/dq (3 x 2, central differences of the
    target at +-delta, the screen-resolution finite difference of the paper), the loss after a
    shift u is ~ (e - J u)^T M (e - J u), M = Phi^T diag(w) Phi / (2 sigma^2 + eps_stab) (or
    without the sigma term for plain L2). Writes b = J^T M e, the entries of J^T M J and the
    residual energy e^T M e, times coverage * the smallest mask of the four samples (the same
    confidence weight as grid_pixel_gradient). The best shift of a node is H^-1 b."""
    p = wp.tid()
    q = pixel_normal_equations(p, image, target_rgb, target_mask, log_variance, grids, g, height, width, weights,
                               ycocg, use_uncertainty, eps_stab, delta, transforms, use_colour)
    pixel_gradient[p] = wp.vec2(q[0], q[1])
    pixel_hessian[p] = wp.vec2(q[2], q[3])
    pixel_cross[p] = wp.vec2(q[4], q[5])
    pixel_gain[p] = wp.vec2(q[6], q[7])
    pixel_gain_energy[p] = wp.vec2(q[8], q[9])


@wp.func
def band_range(band: int, size: int, g: int) -> wp.vec2i:
    """Inclusive pixel range that contains every pixel whose lower node is `band` (one pixel of
    slack each side; lower_node decides)."""
    if g <= 1 or size <= 1:
        return wp.vec2i(0, size - 1)
    step = float(size - 1) / float(g - 1)
    lo = wp.max(int(wp.floor(float(band) * step)) - 1, 0)
    hi = wp.min(int(wp.ceil(float(band + 1) * step)) + 1, size - 1)
    return wp.vec2i(lo, hi)


@wp.kernel(enable_backward=False)
def grid_row_normal_equations(
    image: wp.array(dtype=wp.vec4),
    target_rgb: wp.array(dtype=wp.vec3),
    target_mask: wp.array(dtype=float),
    log_variance: wp.array(dtype=float),
    grids: wp.array(dtype=wp.vec2),
    g: int,
    height: int,
    width: int,
    weights: wp.vec3,
    ycocg: int,
    use_uncertainty: int,
    eps_stab: float,
    delta: float,
    transforms: wp.array(dtype=float),
    use_colour: int,
    upper: wp.array(dtype=vec10),  # [V*g*W] out: per node row i and pixel column x, the sum over
    lower: wp.array(dtype=vec10),  # the rows of band i of (1 - f_y) q (upper) and f_y q (lower)
):
    """dim = V*g*W: the first, vertical half of the reduction of the per-pixel normal equations
    (grid_pixel_normal_equations' quantities q, computed here and never stored) to the nodes.
    Thread (v, i, x) walks the pixel rows y of band i (those whose lower node row is i) down
    column x, so the threads of a warp read neighbouring pixels. Node row i then gets
    upper[v, i, x] + lower[v, i - 1, x] (grid_node_gauss_newton_step): the bilinear weights of
    node_weight_1d, exactly; band g - 1 is the last pixel row alone, all of it on node row g - 1.

    Storing q per pixel and gathering it per node (grid_downsample) wrote and re-read 40 B per
    pixel, and the gather walked each node's support serially: 2.2 s of a 6.8 s paper workload on
    an H100, most of it at the coarse levels whose supports are large."""
    tid = wp.tid()
    x = tid % width
    i = (tid / width) % g
    view = tid / (width * g)
    rows = band_range(i, height, g)
    up = vec10()
    low = vec10()
    for y in range(rows[0], rows[1] + 1):
        gy = grid_coordinate(y, height, g)
        n0 = lower_node(gy, g)
        if n0 == i:
            q = pixel_normal_equations((view * height + y) * width + x, image, target_rgb, target_mask, log_variance,
                                       grids, g, height, width, weights, ycocg, use_uncertainty, eps_stab, delta,
                                       transforms, use_colour)
            f = gy - float(n0)
            if wp.min(n0 + 1, g - 1) == n0:
                up += q
            else:
                up += q * (1.0 - f)
                low += q * f
    upper[tid] = up
    lower[tid] = low


@wp.func
def gauss_newton_offset(offset: wp.vec2, b: wp.vec2, h: wp.vec2, c: wp.vec2, curvature: wp.vec2, smoothing: float,
                        damping: float, min_explained: float, max_step: float, decay: float, noise_floor: float,
                        gv: wp.vec2, ge: wp.vec2, use_gain: int) -> wp.vec2:
    """A node's offset after one step of grid_gauss_newton_step (see there), from its means."""
    hxx = h[0]
    hyy = h[1]
    hxy = c[0]
    energy = c[1]
    bx = b[0]
    by = b[1]
    if use_gain != 0:
        if ge[0] > 0.0:
            # Eliminate the gain a from the 3 x 3 normal equations in (u, a): what is left is
            # what the shift explains beyond a brightness change of the node.
            hxx = hxx - gv[0] * gv[0] / ge[0]
            hyy = hyy - gv[1] * gv[1] / ge[0]
            hxy = hxy - gv[0] * gv[1] / ge[0]
            bx = bx - gv[0] * ge[1] / ge[0]
            by = by - gv[1] * ge[1] / ge[0]
            energy = wp.max(energy - ge[1] * ge[1] / ge[0], 0.0)
    r0 = wp.vec2(bx, by)
    trace = hxx + hyy
    u = wp.vec2(0.0, 0.0)
    det_h = hxx * hyy - hxy * hxy
    if energy > 0.0 and trace > 0.0 and det_h > 1e-12 * trace * trace:
        rho = (hyy * r0[0] * r0[0] - 2.0 * hxy * r0[0] * r0[1] + hxx * r0[1] * r0[1]) / det_h / (energy + noise_floor)
        gate = wp.clamp((rho - min_explained) / (1.0 - min_explained), 0.0, 1.0)
        d = damping * 0.5 * trace
        axx = hxx + d
        ayy = hyy + d
        det = axx * ayy - hxy * hxy
        r = r0 * gate
        u = wp.vec2((ayy * r[0] - hxy * r[1]) / det, (axx * r[1] - hxy * r[0]) / det)
        length = wp.length(u)
        if length > max_step:
            u = u * (max_step / length)
    return offset * (1.0 - decay) + u - curvature * (smoothing / 64.0)


@wp.kernel(enable_backward=False)
def grid_gauss_newton_step(
    node_gradient: wp.array(dtype=wp.vec2),  # [V*g*g] b_n: mean of J^T M e over the node's support
    node_hessian: wp.array(dtype=wp.vec2),  # [V*g*g] mean (H_xx, H_yy)
    node_cross: wp.array(dtype=wp.vec2),  # [V*g*g] mean (H_xy, e^T M e)
    curvature: wp.array(dtype=wp.vec2),  # [V*g*g] L^T L G of the current grids (laplacian_smoothness, lam = 1/2)
    smoothing: float,  # fraction of a full Jacobi relaxation of ||L G||^2 per step, in [0, 1]
    damping: float,  # Levenberg-Marquardt: H + damping * trace(H) / 2 on the diagonal
    min_explained: float,  # below this fraction of the residual energy explained by the shift: no move
    max_step: float,  # largest data move of a node per step, target pixels
    decay: float,  # fraction of the offset given back toward 0 per step (where no evidence holds it)
    noise_floor: float,  # residual energy per pixel (e^T M e) that is noise, not evidence of a shift
    gain: wp.array(dtype=wp.vec2),  # [V*g*g] mean (J_x^T M t, J_y^T M t)
    gain_energy: wp.array(dtype=wp.vec2),  # [V*g*g] mean (t^T M t, t^T M e)
    use_gain: int,  # 1: a per-node gain on the target is fitted with the shift (Schur complement)
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] in/out offsets
):
    """dim = V*g*g. One damped Gauss-Newton step per node, u = (H + mu)^-1 b, plus a relaxation
    step of the Laplacian smoothness, G -= smoothing / 64 * L^T L G (64 bounds the row sums of
    |L^T L|, so the relaxation is stable; constant and linear fields are untouched), after a
    decay G *= 1 - decay: an offset that no evidence holds (one the texture has absorbed, or one
    taken early against a texture still wrong) goes back to 0 instead of staying.

    The data step is scaled by how much of the residual the shift explains, rho = b^T H^-1 b /
    e^T M e (1 for a pure misalignment, 0 where the residual has nothing to do with a shift, as with
    a texture that is still wrong, or noise): (rho - min_explained) / (1 - min_explained), clamped
    to [0, 1]. That keeps grids on aligned targets still instead of chasing texture error, which a
    scale-free optimizer (Adam) turns into full-size steps. The energy is taken plus `noise_floor`
    (per pixel): a residual far below what targets resolve (a texture's last 1e-4 of error) is
    explained by some shift as well as a real misalignment is, so the fraction alone would let
    the grids wander once the texture fits."""
    n = wp.tid()
    grids[n] = gauss_newton_offset(grids[n], node_gradient[n], node_hessian[n], node_cross[n], curvature[n], smoothing,
                                   damping, min_explained, max_step, decay, noise_floor, gain[n], gain_energy[n],
                                   use_gain)


@wp.kernel(enable_backward=False)
def grid_node_gauss_newton_step(
    upper: wp.array(dtype=vec10),  # [V*g*W] from grid_row_normal_equations
    lower: wp.array(dtype=vec10),
    g: int,
    height: int,
    width: int,
    curvature: wp.array(dtype=wp.vec2),  # [V*g*g] L^T L G of the current grids (laplacian_smoothness, lam = 1/2)
    smoothing: float,
    damping: float,
    min_explained: float,
    max_step: float,
    decay: float,
    noise_floor: float,
    use_gain: int,
    grids: wp.array(dtype=wp.vec2),  # [V*g*g] in/out offsets
):
    """dim = V*g*g: the horizontal half of the reduction and the node's step. Node (i, j) sums
    the column sums of its row, upper[i] + lower[i - 1], with the bilinear weights of column j,
    divides by its weight sum over all its pixels (the mean, as grid_downsample with mean = 1),
    and takes the Gauss-Newton step of grid_gauss_newton_step."""
    n = wp.tid()
    j = n % g
    i = (n / g) % g
    view = n / (g * g)
    xr = support_range(j, width, g)
    yr = support_range(i, height, g)
    total = vec10()
    wx_sum = float(0.0)
    for x in range(xr[0], xr[1] + 1):
        wx = node_weight_1d(grid_coordinate(x, width, g), j, g)
        if wx > 0.0:
            k = (view * g + i) * width + x
            q = upper[k]
            if i > 0:
                q = q + lower[k - width]
            total += q * wx
            wx_sum += wx
    wy_sum = float(0.0)
    for y in range(yr[0], yr[1] + 1):
        wy_sum += node_weight_1d(grid_coordinate(y, height, g), i, g)
    wsum = wx_sum * wy_sum
    if wsum > 0.0:
        total = total / wsum
    grids[n] = gauss_newton_offset(grids[n], wp.vec2(total[0], total[1]), wp.vec2(total[2], total[3]),
                                   wp.vec2(total[4], total[5]), curvature[n], smoothing, damping, min_explained,
                                   max_step, decay, noise_floor, wp.vec2(total[6], total[7]),
                                   wp.vec2(total[8], total[9]), use_gain)
