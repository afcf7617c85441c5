"""What the reframing reads of a silhouette, summed on the device (warptex/silhouettes.py): per
pixel row its mass, first moment, mismatch against a matte and background count; the views box-
averaged down for the outline fit; the coverage each grid node gathers.

Why kernels: at 36 x 1024^2 each full-size coverage or matte read back to the host was 151 MB
(13 a run, 1.76 GB in 1.12 s into pageable memory on an H100) and the host's float64 passes over
them took seconds more; these summaries are a few MB a call. Sums run in float64 in a fixed
order (a thread per row, node column or shrunk pixel), so they are deterministic.

Conventions: per-pixel arrays are flat [P = V*H*W], p = (v*H + y)*W + x, as in deformation.py.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

ROW_SUMS = 4  # per row: sum a, sum a * x, sum |a - clamp(b, 0, 1)|, count of a < 0.5


@wp.kernel(enable_backward=False)
def silhouette_rows(
    image: wp.array(dtype=float),  # [P] coverage or matte
    other: wp.array(dtype=float),  # [P] the matte it is compared with (read only with has_other)
    has_other: int,
    width: int,
    rows: wp.array(dtype=wp.float64),  # [V*H*ROW_SUMS] out
):
    """dim = V*H, a thread per pixel row."""
    r = wp.tid()
    base = r * width
    mass = wp.float64(0.0)
    moment = wp.float64(0.0)
    mismatch = wp.float64(0.0)
    background = wp.float64(0.0)
    for x in range(width):
        value = image[base + x]
        a = wp.float64(value)
        mass += a
        moment += a * wp.float64(x)
        if has_other != 0:
            mismatch += wp.abs(a - wp.float64(wp.clamp(other[base + x], 0.0, 1.0)))
        if value < 0.5:
            background += wp.float64(1.0)
    rows[r * 4 + 0] = mass
    rows[r * 4 + 1] = moment
    rows[r * 4 + 2] = mismatch
    rows[r * 4 + 3] = background


@wp.kernel(enable_backward=False)
def shrink_views(
    image: wp.array(dtype=float),  # [P]
    height: int,
    width: int,
    factor: int,
    out_height: int,
    out_width: int,
    out: wp.array(dtype=wp.float64),  # [V*out_height*out_width] out: factor x factor box means
):
    """dim = V*out_height*out_width."""
    i = wp.tid()
    x = i % out_width
    y = (i / out_width) % out_height
    v = i / (out_width * out_height)
    total = wp.float64(0.0)
    for dy in range(factor):
        row = (v * height + y * factor + dy) * width + x * factor
        for dx in range(factor):
            total += wp.float64(image[row + dx])
    out[i] = total / wp.float64(factor * factor)


@wp.kernel(enable_backward=False)
def node_weight_columns(
    coverage: wp.array(dtype=float),  # [P]
    weights_y: wp.array(dtype=wp.float64),  # [H*g] each node's bilinear weight on each pixel row
    first_row: wp.array(dtype=wp.int32),  # [g] the rows node i has a weight on: [first, last)
    last_row: wp.array(dtype=wp.int32),  # [g]
    height: int,
    width: int,
    g: int,
    out: wp.array(dtype=wp.float64),  # [V*g*W] out: sum_y weights_y[y, i] coverage[v, y, x]
):
    """dim = V*g*W: node row i's weight gathered down each pixel column."""
    t = wp.tid()
    x = t % width
    i = (t / width) % g
    v = t / (width * g)
    total = wp.float64(0.0)
    for y in range(first_row[i], last_row[i]):
        total += weights_y[y * g + i] * wp.float64(coverage[(v * height + y) * width + x])
    out[t] = total
