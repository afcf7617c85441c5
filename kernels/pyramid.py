"""The coarse levels of the grids' alignment pyramid: a separable Gaussian blur of every view of the
rendering and of the target, as they are (premultiplied, over black), with zero addressing.

Why: at a coarse level the grids must find shifts of several pixels. The sharp images give the
Gauss-Newton step a basin of about a pixel (a periodic texture, such as a checker of a few pixels,
even locks it onto the wrong period), and the texture the warm-up fitted to misaligned views is
itself a ghosted average. Low-passed, the object's outline against the black background (both
images are premultiplied by their coverage / mask) becomes a ramp several pixels wide that
pulls the whole view toward the target's silhouette.

Conventions: per-pixel arrays are flat [P = V*H*W], p = (v*H + y)*W + x, as in deformation.py.
`taps` holds the 2r+1 normalized weights of one axis (warptex/deformation.gaussian_taps);
samples outside the image are 0.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def axis_neighbour(p: int, k: int, height: int, width: int, axis: int) -> int:
    """Index of the pixel k steps from p along x (axis 0) or y (axis 1) in p's view; -1 outside."""
    x = p % width
    y = (p / width) % height
    if axis == 0:
        x += k
    else:
        y += k
    if x < 0 or x >= width or y < 0 or y >= height:
        return -1
    return p + k if axis == 0 else p + k * width


@wp.kernel(enable_backward=False)
def blur_axis_rgba_split(
    src: wp.array(dtype=wp.vec4),  # [P] rendering: premultiplied rgb, coverage in .w
    taps: wp.array(dtype=float),  # [2r+1]
    radius: int,
    height: int,
    width: int,
    axis: int,
    dst_rgb: wp.array(dtype=wp.vec3),  # [P] out: rgb of the blurred rendering
    dst_a: wp.array(dtype=float),  # [P] out: its .w
):
    """dim = P. The first axis of the blur of the rendering, written as rgb and alpha apart: the
    grids' warped target and pixel weight, stale during a grid step, hold it, so the blur needs no
    vec4 scratch of its own (16 B a pixel at the run's peak)."""
    p = wp.tid()
    acc = wp.vec4(0.0)
    for k in range(-radius, radius + 1):
        q = axis_neighbour(p, k, height, width, axis)
        if q >= 0:
            acc += src[q] * taps[k + radius]
    dst_rgb[p] = wp.vec3(acc[0], acc[1], acc[2])
    dst_a[p] = acc[3]


@wp.kernel(enable_backward=False)
def blur_axis_rgba_join(
    src_rgb: wp.array(dtype=wp.vec3),  # [P] blur_axis_rgba_split's rgb
    src_a: wp.array(dtype=float),  # [P] and alpha
    taps: wp.array(dtype=float),  # [2r+1]
    radius: int,
    height: int,
    width: int,
    axis: int,
    support: float,  # > 0: .w of the result becomes 1 where the blurred coverage exceeds it, else 0
    dst: wp.array(dtype=wp.vec4),  # [P] out
):
    """dim = P. The second axis of the blur of the rendering, from the split first pass, the same
    sums in the same order as one vec4 pass. With `support`, .w turns from blurred coverage into
    the pixel's weight in the grid fit: 1 wherever the blurred object reaches, so the pixels just
    outside the outline, where a misaligned silhouette shows, count as much as those inside."""
    p = wp.tid()
    acc = wp.vec4(0.0)
    for k in range(-radius, radius + 1):
        q = axis_neighbour(p, k, height, width, axis)
        if q >= 0:
            c = src_rgb[q]
            acc += wp.vec4(c[0], c[1], c[2], src_a[q]) * taps[k + radius]
    if support > 0.0:
        acc[3] = wp.where(acc[3] > support, 1.0, 0.0)
    dst[p] = acc


@wp.kernel(enable_backward=False)
def blur_axis_rgb(
    src: wp.array(dtype=wp.vec3),  # [P] target: linear rgb
    mask: wp.array(dtype=float),  # [P] its mask, multiplied in where use_mask (the first pass)
    use_mask: int,
    taps: wp.array(dtype=float),  # [2r+1]
    radius: int,
    height: int,
    width: int,
    axis: int,
    dst: wp.array(dtype=wp.vec3),  # [P] out
):
    """dim = P. One axis of the blur of the target. The first pass multiplies by the mask: a target
    already premultiplied loses only the fraction of its edge pixels' alpha a second time, and a
    straight-alpha one is composited over black like the rendering."""
    p = wp.tid()
    acc = wp.vec3(0.0)
    for k in range(-radius, radius + 1):
        q = axis_neighbour(p, k, height, width, axis)
        if q >= 0:
            value = src[q] * taps[k + radius]
            if use_mask != 0:
                value = value * mask[q]
            acc += value
    dst[p] = acc
