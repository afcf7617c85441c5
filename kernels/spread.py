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
def row_sums(
    s: wp.array(dtype=float),  # [V*H*W] log-variance
    material: wp.array(dtype=wp.int32),  # [V*H*W] uv map material, -1 = not covered
    height: int,
    width: int,
    radius: int,
    a: wp.array(dtype=float),  # out: sum of s over the covered pixels of the row's 2 r + 1 window
    b: wp.array(dtype=float),  # out: how many of them are covered
):
    """The window's first, horizontal pass. dim = V*H*W."""
    p = wp.tid()
    row = p - p % width
    x = p % width
    sa = float(0.0)
    sb = float(0.0)
    for d in range(-radius, radius + 1):
        q = row + reflect(x + d, width)
        if material[q] >= 0:
            sa = sa + s[q]
            sb = sb + 1.0
    a[p] = sa
    b[p] = sb


@wp.kernel(enable_backward=False)
def raise_to_column_mean(
    a: wp.array(dtype=float),  # [V*H*W] row_sums'
    b: wp.array(dtype=float),
    material: wp.array(dtype=wp.int32),
    height: int,
    width: int,
    radius: int,
    s: wp.array(dtype=float),  # in/out
):
    """The vertical pass, then s = max(s, sum a / sum b) on covered pixels (the pixel counts
    itself, so the count is > 0). It reads only a and b of other pixels, so s is written in
    place. dim = V*H*W."""
    p = wp.tid()
    if material[p] < 0:
        return
    view = p - p % (height * width)
    y = (p % (height * width)) // width
    x = p % width
    sa = float(0.0)
    sb = float(0.0)
    for d in range(-radius, radius + 1):
        q = view + reflect(y + d, height) * width + x
        sa = sa + a[q]
        sb = sb + b[q]
    if sb > 0.0:
        s[p] = wp.max(s[p], sa / sb)
