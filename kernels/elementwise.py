"""Small elementwise kernels the optimizer needs between the bigger stages."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def multiply(a: wp.array(dtype=float), b: wp.array(dtype=float), out: wp.array(dtype=float)):
    """out = a * b, dim = n (e.g. pixel weight = warped target mask * coverage)."""
    i = wp.tid()
    out[i] = a[i] * b[i]
