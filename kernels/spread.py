"""Distrust spread in image space (`OptimizeConfig.uncertainty_spread`): each view's log-variance
s raised to its own masked box mean, s <- max(s, mean of s over the covered pixels of a K x K
window). A hallucinated box over texels that several views see is flagged by the uncertainty;
its pixels over texels that one clean and one boxed view share are not, because the texture
followed the box before the uncertainty learned it, and there the clean pixel looks like the
outlier (docs/results/session31/experiments/torus_split.py). The mean hands the flagged part's
distrust to the rest of the box. Borders reflect (scipy.ndimage's mode "reflect"), so the numpy
reference is uniform_filter (tests/test_spread.py)."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def reflect(i: int, n: int):
    """scipy's "reflect" index (d c b a | a b c d | d c b a) for |overhang| <= n."""
    j = i
    if j < 0:
        j = -j - 1
    if j >= n:
        j = 2 * n - j - 1
    return j


@wp.kernel(enable_backward=False)
def masked_values(
    s: wp.array(dtype=float),  # [V*H*W] log-variance
    material: wp.array(dtype=wp.int32),  # [V*H*W] uv map material, -1 = not covered
    a: wp.array(dtype=float),  # out: s where covered, else 0
    b: wp.array(dtype=float),  # out: 1 where covered, else 0
):
    """dim = V*H*W."""
    p = wp.tid()
    if material[p] >= 0:
        a[p] = s[p]
        b[p] = 1.0
    else:
        a[p] = 0.0
        b[p] = 0.0


@wp.kernel(enable_backward=False)
def box_sum(
    a: wp.array(dtype=float),  # [V*H*W]
    b: wp.array(dtype=float),  # [V*H*W]
    height: int,
    width: int,
    radius: int,
    along_x: int,  # 1: the window runs along x, 0: along y
    a_out: wp.array(dtype=float),
    b_out: wp.array(dtype=float),
):
    """Sums of a and b over 2 * radius + 1 pixels along one axis of each view. dim = V*H*W."""
    p = wp.tid()
    base = p - p % (height * width)
    y = (p % (height * width)) // width
    x = p % width
    sa = float(0.0)
    sb = float(0.0)
    for d in range(-radius, radius + 1):
        q = int(0)
        if along_x != 0:
            q = base + y * width + reflect(x + d, width)
        else:
            q = base + reflect(y + d, height) * width + x
        sa = sa + a[q]
        sb = sb + b[q]
    a_out[p] = sa
    b_out[p] = sb


@wp.kernel(enable_backward=False)
def raise_to_mean(
    a: wp.array(dtype=float),  # [V*H*W] box sums of s over covered pixels
    b: wp.array(dtype=float),  # [V*H*W] box counts of covered pixels
    material: wp.array(dtype=wp.int32),
    s: wp.array(dtype=float),  # in/out
):
    """s = max(s, a / b) on covered pixels (b > 0 there: the pixel counts itself). dim = V*H*W."""
    p = wp.tid()
    if material[p] >= 0 and b[p] > 0.0:
        s[p] = wp.max(s[p], a[p] / b[p])
