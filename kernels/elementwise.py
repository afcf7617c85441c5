"""Small elementwise kernels the optimizer needs between the bigger stages."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.kernel(enable_backward=False)
def multiply(a: wp.array(dtype=float), b: wp.array(dtype=float), out: wp.array(dtype=float)):
    """out = a * b, dim = n (e.g. pixel weight = warped target mask * coverage)."""
    i = wp.tid()
    out[i] = a[i] * b[i]


@wp.kernel(enable_backward=False)
def uv_map_material(
    material: wp.array(dtype=wp.int32),  # [P] G-buffer material, -1 background
    triangle: wp.array(dtype=wp.int32),  # [P] G-buffer triangle, -1 background
    has_uv: wp.array(dtype=wp.int32),  # [T] 1 where the triangle has uvs on a textured material
    out_material: wp.array(dtype=wp.int32),  # [P] material, -1 also where the part has no uv
    out_coverage: wp.array(dtype=float),  # [P] 1 on any surface (textured or not), else 0
):
    """dim = P. The optimizer must never scatter into parts without UVs, but they still cover
    pixels (their colour comes from material factors)."""
    p = wp.tid()
    m = material[p]
    t = triangle[p]
    out_coverage[p] = wp.where(m >= 0, 1.0, 0.0)
    if t >= 0 and has_uv[t] != 0:
        out_material[p] = m
    else:
        out_material[p] = -1


@wp.kernel(enable_backward=False)
def alpha_channel(image: wp.array(dtype=wp.vec4), out: wp.array(dtype=float)):
    """out = image.w, dim = P (the supersampled coverage of a render)."""
    p = wp.tid()
    out[p] = image[p][3]


@wp.kernel(enable_backward=False)
def clamp_rgb(image: wp.array(dtype=wp.vec4)):
    """rgb = clamp(rgb, 0, 1) in place, dim = P: an 8-bit (LDR) framebuffer saturates."""
    p = wp.tid()
    c = image[p]
    image[p] = wp.vec4(wp.clamp(c[0], 0.0, 1.0), wp.clamp(c[1], 0.0, 1.0), wp.clamp(c[2], 0.0, 1.0), c[3])


@wp.kernel(enable_backward=False)
def fill_per_view(values: wp.array(dtype=float), pixels_per_view: int, out: wp.array(dtype=float)):
    """out[p] = values[p // pixels_per_view], dim = P (e.g. each view's initial log-variance),
    without building and uploading a [P] host array."""
    p = wp.tid()
    out[p] = values[p // pixels_per_view]


@wp.kernel(enable_backward=False)
def check_finite(values: wp.array(dtype=float), lo: float, hi: float, slot: int, bad: wp.array(dtype=wp.int32)):
    """dim = n. Counts NaN / inf values into bad[slot]; clamps the finite ones to [lo, hi] in
    place when lo <= hi (masks live in [0, 1]). Checking uploaded inputs here costs a read of
    the device copy instead of host passes over hundreds of MB."""
    i = wp.tid()
    x = values[i]
    if not wp.isfinite(x):
        wp.atomic_add(bad, slot, 1)
    elif lo <= hi:
        values[i] = wp.clamp(x, lo, hi)


@wp.kernel(enable_backward=False)
def split_rgba(rgba: wp.array(dtype=wp.vec4), rgb: wp.array(dtype=wp.vec3), alpha: wp.array(dtype=float)):
    """rgb, alpha = rgba.xyz, rgba.w, dim = P: RGBA targets are uploaded as they are and split
    here, instead of copying their strided rgb and alpha views on the host."""
    p = wp.tid()
    c = rgba[p]
    rgb[p] = wp.vec3(c[0], c[1], c[2])
    alpha[p] = c[3]


@wp.kernel(enable_backward=False)
def channel_leak(image: wp.array(dtype=wp.vec4), image_plus: wp.array(dtype=wp.vec4), weight: wp.array(dtype=float),
                 out: wp.array(dtype=float)):
    """out[0] = max |dI_r|, out[1] = max(|dI_g|, |dI_b|) over pixels of nonzero weight, between a
    render and one with channel 0 of a map raised (warptex.optimize._probe_channels). out is
    accumulated with atomic max: zero it first. dim = P."""
    p = wp.tid()
    if weight[p] == 0.0:
        return
    d = image_plus[p] - image[p]
    wp.atomic_max(out, 0, wp.abs(d[0]))
    wp.atomic_max(out, 1, wp.max(wp.abs(d[1]), wp.abs(d[2])))
