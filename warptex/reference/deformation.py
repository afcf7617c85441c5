"""numpy reference of kernels/deformation.py (deformation grids), same conventions: grids
[V, g, g, 2] offsets in target pixels, 'align corners' node placement, images [V, H, W, C].

Written independently of the kernels where it matters: the downsampling here is the literal
per-pixel scatter (np.add.at), the kernel a per-node gather.
"""
import numpy as np

from .robust import robust_loss


def _axis_weights(size, g):
    """Per pixel index along an axis: (lower node [size] int, upper node [size] int, fraction [size])."""
    coordinate = np.arange(size, dtype=np.float64) * (g - 1) / (size - 1) if size > 1 else np.zeros(1)
    n0 = np.clip(np.floor(coordinate).astype(np.int64), 0, g - 1)
    n1 = np.minimum(n0 + 1, g - 1)
    return n0, n1, coordinate - n0


def upsample_grid_dense(grids, height, width):
    """Offsets at every pixel centre: grids [V, g, g, 2] -> [V, H, W, 2] float64, target pixels."""
    grids = np.asarray(grids, np.float64)
    g = grids.shape[1]
    i0, i1, fy = _axis_weights(height, g)
    j0, j1, fx = _axis_weights(width, g)
    fx = fx[None, None, :, None]
    fy = fy[None, :, None, None]
    top = grids[:, i0][:, :, j0] * (1 - fx) + grids[:, i0][:, :, j1] * fx
    bottom = grids[:, i1][:, :, j0] * (1 - fx) + grids[:, i1][:, :, j1] * fx
    return top * (1 - fy) + bottom * fy


def _bilinear(image, sx, sy, clamp):
    """Sample image [V, H, W, C] at continuous pixel coords sx, sy [V, H, W] (texel centres at
    integers). clamp=True: clamp-to-edge; False: texels outside the image read 0."""
    V, H, W, _ = image.shape
    x0 = np.floor(sx).astype(np.int64)
    y0 = np.floor(sy).astype(np.int64)
    fx = (sx - x0)[..., None]
    fy = (sy - y0)[..., None]
    v = np.arange(V)[:, None, None]

    def texel(x, y):
        if clamp:
            return image[v, np.clip(y, 0, H - 1), np.clip(x, 0, W - 1)]
        inside = ((x >= 0) & (x < W) & (y >= 0) & (y < H))[..., None]
        return image[v, np.clip(y, 0, H - 1), np.clip(x, 0, W - 1)] * inside

    top = texel(x0, y0) * (1 - fx) + texel(x0 + 1, y0) * fx
    bottom = texel(x0, y0 + 1) * (1 - fx) + texel(x0 + 1, y0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def _catmull_rom(t):
    """[..., 4] weights of the taps at -1, 0, 1, 2 for t in [0, 1)."""
    t2, t3 = t * t, t * t * t
    return np.stack([0.5 * (-t3 + 2 * t2 - t), 0.5 * (3 * t3 - 5 * t2 + 2),
                     0.5 * (-3 * t3 + 4 * t2 + t), 0.5 * (t3 - t2)], axis=-1)


def _cubic(image, sx, sy):
    """Catmull-Rom, clamp-to-edge sample of image [V, H, W, C] at sx, sy [V, H, W]."""
    V, H, W, _ = image.shape
    x0 = np.floor(sx).astype(np.int64)
    y0 = np.floor(sy).astype(np.int64)
    wx, wy = _catmull_rom(sx - x0), _catmull_rom(sy - y0)
    v = np.arange(V)[:, None, None]
    out = 0.0
    for j in range(4):
        for i in range(4):
            texel = image[v, np.clip(y0 - 1 + j, 0, H - 1), np.clip(x0 - 1 + i, 0, W - 1)]
            out = out + texel * (wx[..., i] * wy[..., j])[..., None]
    return out


def _sample_points(offsets):
    V, H, W, _ = offsets.shape
    sx = np.arange(W, dtype=np.float64)[None, None, :] + offsets[..., 0]
    sy = np.arange(H, dtype=np.float64)[None, :, None] + offsets[..., 1]
    return sx, sy


def sample_target(target_rgb, target_mask, offsets):
    """target_rgb [V,H,W,3] (Catmull-Rom, clamp-to-edge), target_mask [V,H,W] (bilinear, zero
    outside), offsets [V,H,W,2] -> (rgb [V,H,W,3], mask [V,H,W]) sampled at p + offset."""
    target_rgb = np.asarray(target_rgb, np.float64)
    target_mask = np.asarray(target_mask, np.float64)
    sx, sy = _sample_points(offsets)
    rgb = _cubic(target_rgb, sx, sy)
    mask = _bilinear(target_mask[..., None], sx, sy, clamp=False)[..., 0]
    return rgb, mask


def warp_targets(target_rgb, target_mask, grids):
    """W(I_tgt, G): target_rgb [V,H,W,3], target_mask [V,H,W], grids [V,g,g,2]
    -> (warped rgb [V,H,W,3], warped mask [V,H,W])."""
    _, H, W, _ = np.shape(target_rgb)
    return sample_target(target_rgb, target_mask, upsample_grid_dense(grids, H, W))


def pixel_loss(image, target_rgb, offsets, log_variance, weights, ycocg, use_uncertainty, eps_stab):
    """Unmasked robust loss [V,H,W] of each pixel with its target sampled at p + offsets [V,H,W,2]."""
    rgb, _ = sample_target(target_rgb, np.ones(np.shape(target_rgb)[:3]), offsets)
    e = np.asarray(image, np.float64)[..., :3] - rgb
    return robust_loss(e, np.asarray(log_variance, np.float64), weights, ycocg, use_uncertainty, eps_stab)


def grid_pixel_gradient(image, target_rgb, target_mask, log_variance, grids, weights, ycocg,
                        use_uncertainty, eps_stab, delta=0.5):
    """image [V,H,W,4] (coverage in [..., 3]), target_rgb [V,H,W,3], target_mask [V,H,W],
    log_variance [V,H,W], grids [V,g,g,2] -> [V,H,W,2]: central FD of the loss w.r.t. the offset
    times coverage times the smallest mask of the four FD samples (see the kernel's docstring)."""
    image = np.asarray(image, np.float64)
    _, H, W, _ = image.shape
    offsets = upsample_grid_dense(grids, H, W)
    args = (log_variance, weights, ycocg, use_uncertainty, eps_stab)
    gradient = np.zeros(offsets.shape)
    masks = []
    for axis in (0, 1):
        step = np.zeros(2)
        step[axis] = delta
        plus = pixel_loss(image, target_rgb, offsets + step, *args)
        minus = pixel_loss(image, target_rgb, offsets - step, *args)
        gradient[..., axis] = (plus - minus) / (2 * delta)
        masks += [sample_target(target_rgb, target_mask, offsets + step)[1],
                  sample_target(target_rgb, target_mask, offsets - step)[1]]
    weight = image[..., 3] * np.minimum.reduce(masks)
    weight = np.where((image[..., 3] > 0) & (weight > 0), weight, 0.0)
    return gradient * weight[..., None]


def grid_downsample(pixel_gradient, g, mean=True):
    """Transpose of upsample_grid_dense: pixel_gradient [V,H,W,2] -> (grid gradient [V,g,g,2],
    node weight sum [V,g,g]); mean=True divides by the weight sum where it is > 0."""
    pixel_gradient = np.asarray(pixel_gradient, np.float64)
    V, H, W, _ = pixel_gradient.shape
    i0, i1, fy = _axis_weights(H, g)
    j0, j1, fx = _axis_weights(W, g)
    grad = np.zeros((V, g, g, 2))
    weight = np.zeros((V, g, g))
    ii, jj = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    for rows, wy in ((i0[ii], 1 - fy[ii]), (i1[ii], fy[ii])):
        for cols, wx in ((j0[jj], 1 - fx[jj]), (j1[jj], fx[jj])):
            w = wy * wx
            for v in range(V):
                np.add.at(grad[v], (rows, cols), pixel_gradient[v] * w[..., None])
                np.add.at(weight[v], (rows, cols), w)
    if mean:
        grad = np.where(weight[..., None] > 0, grad / np.where(weight > 0, weight, 1.0)[..., None], grad)
    return grad, weight


def laplacian(grids):
    """4-neighbour Laplacian, replicate boundary: grids [V,g,g,2] -> [V,g,g,2]."""
    grids = np.asarray(grids, np.float64)
    padded = np.pad(grids, ((0, 0), (1, 1), (1, 1), (0, 0)), mode="edge")
    return (padded[:, :-2, 1:-1] + padded[:, 2:, 1:-1] + padded[:, 1:-1, :-2] + padded[:, 1:-1, 2:]
            - 4 * grids)


def smoothness_loss(grids, lam):
    """lam * sum ||Lap G||^2 per view: [V] (px^2)."""
    lap = laplacian(grids)
    return lam * (lap * lap).sum(axis=(1, 2, 3))


def smoothness_gradient(grids, lam):
    """d smoothness_loss / d grids = 2 lam L^T L G, [V,g,g,2]; L is symmetric under the replicate
    boundary, so L^T = L."""
    return 2 * lam * laplacian(laplacian(grids))


def _phi_matrix(weights, ycocg):
    """M0 = Phi^T diag(w) Phi (3 x 3): ||Phi(e)||_w^2 = e^T M0 e."""
    from .robust import YCOCG

    phi = np.asarray(YCOCG, np.float64) if ycocg else np.eye(3)
    return phi.T @ np.diag(np.asarray(weights, np.float64)) @ phi


def grid_pixel_normal_equations(image, target_rgb, target_mask, log_variance, grids, weights, ycocg,
                                use_uncertainty, eps_stab, delta, colour=None):
    """Reference of kernels/deformation.grid_pixel_normal_equations: -> (b [V,H,W,2], (Hxx, Hyy)
    [V,H,W,2], (Hxy, e^T M e) [V,H,W,2], (J_x^T M t, J_y^T M t) [V,H,W,2], (t^T M t, t^T M e)
    [V,H,W,2], t the target as compared); colour: [V,3,4] per-view maps of the target or None."""
    image = np.asarray(image, np.float64)
    V, H, W, _ = image.shape
    offsets = upsample_grid_dense(grids, H, W)
    ones = np.ones((V, H, W))

    def target_at(shift):
        rgb, _ = sample_target(target_rgb, ones, offsets + shift)
        if colour is not None:
            c = np.asarray(colour, np.float64)
            rgb = np.einsum("vrc,vhwc->vhwr", c[:, :, :3], rgb) + c[:, None, None, :, 3]
        return rgb

    e = image[..., :3] - target_at(np.zeros(2))
    jx = (target_at(np.array([delta, 0.0])) - target_at(np.array([-delta, 0.0]))) / (2 * delta)
    jy = (target_at(np.array([0.0, delta])) - target_at(np.array([0.0, -delta]))) / (2 * delta)
    masks = [sample_target(target_rgb, target_mask, offsets + s)[1]
             for s in (np.array([delta, 0.0]), np.array([-delta, 0.0]), np.array([0.0, delta]), np.array([0.0, -delta]))]
    weight = image[..., 3] * np.minimum.reduce(masks)
    weight = np.where((image[..., 3] > 0) & (weight > 0), weight, 0.0)
    if use_uncertainty:
        weight = weight / (2.0 * np.exp(np.asarray(log_variance, np.float64)) + eps_stab)
    m0 = _phi_matrix(weights, ycocg)
    dot = lambda a, b: np.einsum("...i,ij,...j->...", a, m0, b)  # noqa: E731
    b = np.stack([dot(jx, e), dot(jy, e)], -1) * weight[..., None]
    h = np.stack([dot(jx, jx), dot(jy, jy)], -1) * weight[..., None]
    c = np.stack([dot(jx, jy), dot(e, e)], -1) * weight[..., None]
    t = image[..., :3] - e  # the target as compared (after its colour map)
    gain = np.stack([dot(jx, t), dot(jy, t)], -1) * weight[..., None]
    gain_energy = np.stack([dot(t, t), dot(t, e)], -1) * weight[..., None]
    return b, h, c, gain, gain_energy


def grid_gauss_newton_step(grids, b, h, c, curvature, smoothing, damping, min_explained, max_step, decay=0.0,
                           noise_floor=0.0, gain=None, gain_energy=None):
    """Reference of kernels/deformation.grid_gauss_newton_step on node arrays [V,g,g,2]."""
    grids = np.asarray(grids, np.float64).copy()
    b, h, c = (np.asarray(a, np.float64) for a in (b, h, c))
    hxx, hyy, hxy, energy = h[..., 0], h[..., 1], c[..., 0], c[..., 1]
    if gain is not None:  # the gain on the target eliminated (Schur complement)
        g, ge = np.asarray(gain, np.float64), np.asarray(gain_energy, np.float64)
        tt = np.where(ge[..., 0] > 0, ge[..., 0], 1.0)
        on = ge[..., 0] > 0
        hxx = np.where(on, hxx - g[..., 0] ** 2 / tt, hxx)
        hyy = np.where(on, hyy - g[..., 1] ** 2 / tt, hyy)
        hxy = np.where(on, hxy - g[..., 0] * g[..., 1] / tt, hxy)
        b = np.where(on[..., None], b - g * (ge[..., 1] / tt)[..., None], b)
        energy = np.where(on, np.maximum(energy - ge[..., 1] ** 2 / tt, 0.0), energy)
    trace = hxx + hyy
    det_h = hxx * hyy - hxy * hxy
    ok = (energy > 0) & (trace > 0) & (det_h > 1e-12 * trace * trace)
    safe = lambda a: np.where(ok, a, 1.0)  # noqa: E731
    rho = (hyy * b[..., 0] ** 2 - 2 * hxy * b[..., 0] * b[..., 1] + hxx * b[..., 1] ** 2) / safe(det_h) / safe(energy + noise_floor)
    gate = np.clip((rho - min_explained) / (1 - min_explained), 0, 1)
    d = damping * 0.5 * trace
    axx, ayy = hxx + d, hyy + d
    det = safe(axx * ayy - hxy * hxy)
    r = b * gate[..., None]
    u = np.stack([(ayy * r[..., 0] - hxy * r[..., 1]) / det, (axx * r[..., 1] - hxy * r[..., 0]) / det], -1)
    length = np.linalg.norm(u, axis=-1, keepdims=True)
    u = np.where(length > max_step, u * max_step / np.maximum(length, 1e-30), u)
    u = np.where(ok[..., None], u, 0.0)
    return grids * (1.0 - decay) + u - np.asarray(curvature, np.float64) * (smoothing / 64.0)


def blur_views(images, taps, mask=None, support=0.0, axes=(2, 1)):
    """Reference of the two passes of kernels/pyramid.py over [V,H,W,C] images: each view
    correlated with `taps` along x, then y, zero outside the image; `mask` [V,H,W] multiplies
    the input first; with `support` > 0 channel 4 becomes 1 where the blurred value exceeds it.
    `axes`: the array axes blurred, in turn (2 = x, 1 = y; (2,) the first pass alone)."""
    from scipy.ndimage import correlate1d

    out = np.asarray(images, np.float64)
    if mask is not None:
        out = out * np.asarray(mask, np.float64)[..., None]
    taps = np.asarray(taps, np.float64)
    for axis in axes:
        out = correlate1d(out, taps, axis=axis, mode="constant")
    if support > 0:
        out[..., 3] = np.where(out[..., 3] > support, 1.0, 0.0)
    return out


def move_field(field, maps):
    """Reference of kernels/deformation.move_field: each view of `field` [V,H,W] sampled at
    maps[v] @ (x, y, 1) (maps [V,2,3], pixel indices, x right, y down), bilinear, clamp to edge."""
    from scipy.ndimage import affine_transform

    out = []
    for f, m in zip(field, np.asarray(maps, np.float64)):
        # scipy's coordinates are (row, column): swap the axes of the map.
        swap = np.array([[m[1, 1], m[1, 0]], [m[0, 1], m[0, 0]]])
        out.append(affine_transform(np.asarray(f, np.float64), swap, (m[1, 2], m[0, 2]), order=1, mode="nearest"))
    return np.stack(out)