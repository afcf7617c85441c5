"""A matte with its edge moved along its normal (warptex/matte.py): each pixel's signed distance
to the silhouette's edge, found by a search over a small square window, then a one-pixel ramp at
the moved edge; and a rendering cut out by such a matte.

Why a kernel: the grids' outline comparison needs every view's matte (or the rendering's
coverage) moved by the erosion the views share (background removal's), once per run and per
camera move; at 36 x 1024^2 the host's exact distance transform took seconds, and the edge
moves by a pixel or two, which a 7 x 7 window covers.

Conventions: per-pixel arrays are flat [P = V*H*W], p = (v*H + y)*W + x, as in deformation.py.
A pixel is inside where its mask is above 0.5; its distance is to the nearest pixel centre of
the other side, minus half a pixel (the edge lies between the two), signed negative inside.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def move_mask_edge(
    mask: wp.array(dtype=float),  # [P] target matte, 0..1
    grow: float,  # pixels the edge moves outward (negative: inward)
    radius: int,  # search window half-size, pixels (> |grow| + 1): distances cap at it
    height: int,
    width: int,
    moved: wp.array(dtype=float),  # [P] out: clip(0.5 + grow - signed distance, 0, 1)
):
    """dim = P. Distances beyond `radius` (whose pixels may lie outside the square window) count
    as `radius`: deep inside 1, far outside 0 for any |grow| < radius - 1."""
    p = wp.tid()
    x = p % width
    y = (p / width) % height
    base = p - (y * width + x)
    inside = mask[p] > 0.5
    cap = radius * radius
    best = cap
    for dy in range(-radius, radius + 1):
        yy = y + dy
        if yy < 0 or yy >= height:
            continue
        for dx in range(-radius, radius + 1):
            xx = x + dx
            if xx < 0 or xx >= width:
                continue
            if (mask[base + yy * width + xx] > 0.5) != inside:
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best = d2
    distance = wp.sqrt(float(best)) - 0.5
    signed = distance
    if inside:
        signed = -distance
    moved[p] = wp.clamp(0.5 + grow - signed, 0.0, 1.0)


@wp.kernel(enable_backward=False)
def cut_rgba(
    image: wp.array(dtype=wp.vec4),  # [P] rendering, premultiplied rgb and coverage
    matte: wp.array(dtype=float),  # [P] 0..1
    out: wp.array(dtype=wp.vec4),  # [P] out: image * matte (all four channels)
):
    """dim = P. The rendering cut out by a matte (its coverage eroded as the targets' mattes are),
    so that its outline over black sits where the targets' does."""
    p = wp.tid()
    out[p] = image[p] * matte[p]
