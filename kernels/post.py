"""Engine post-processing: exposure, ACES filmic tonemapping, exact sRGB transfer functions, and the
supersampling resolve (box downsample)."""
import warp as wp

wp.set_module_options({"enable_backward": False})

TONEMAP_NONE = wp.constant(0)
TONEMAP_ACES = wp.constant(1)
TONEMAPS = {"none": 0, "aces": 1}


@wp.func
def aces_channel(x: float) -> float:
    x = wp.max(x, 0.0)
    return wp.clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


@wp.func
def aces_filmic(c: wp.vec3) -> wp.vec3:
    """Narkowicz's 2015 fit of the ACES filmic curve, per channel, output in [0, 1].

    Applied to the input as is (no built-in 0.6 pre-exposure: use the exposure stops for that);
    negative inputs count as 0.
    """
    return wp.vec3(aces_channel(c[0]), aces_channel(c[1]), aces_channel(c[2]))


@wp.func
def srgb_encode_channel(x: float) -> float:
    if x <= 0.0031308:
        return 12.92 * x
    return 1.055 * wp.pow(x, 1.0 / 2.4) - 0.055


@wp.func
def srgb_decode_channel(x: float) -> float:
    if x <= 0.04045:
        return x / 12.92
    return wp.pow((x + 0.055) / 1.055, 2.4)


@wp.func
def srgb_encode(c: wp.vec3) -> wp.vec3:
    """Linear -> sRGB (exact IEC 61966-2-1 piecewise curve), per channel."""
    return wp.vec3(srgb_encode_channel(c[0]), srgb_encode_channel(c[1]), srgb_encode_channel(c[2]))


@wp.func
def srgb_decode(c: wp.vec3) -> wp.vec3:
    """sRGB -> linear (exact piecewise inverse of `srgb_encode`), per channel."""
    return wp.vec3(srgb_decode_channel(c[0]), srgb_decode_channel(c[1]), srgb_decode_channel(c[2]))


@wp.func
def post_process(c: wp.vec3, exposure: float, tonemap: int) -> wp.vec3:
    """rgb * 2^exposure (EV stops), then the tonemap (0 = none, 1 = ACES filmic). Output linear."""
    e = c
    if exposure != 0.0:  # the same for every pixel: no pow per pixel in the common case
        e = c * wp.pow(2.0, exposure)
    if tonemap == TONEMAP_ACES:
        return aces_filmic(e)
    return e


@wp.kernel(enable_backward=False)
def downsample_box(
    src: wp.array(dtype=wp.vec4),  # [V * (k*height) * (k*width)] supersampled image
    k: int,
    height: int,  # output height
    width: int,  # output width
    out: wp.array(dtype=wp.vec4),  # [V * height * width]
):
    """Resolve k x k supersamples per output pixel by their mean. Launch dim = V * height * width.

    Background samples are vec4(0), so the mean alpha is the coverage and the mean rgb is
    premultiplied by it (not divided back), as a hardware MSAA resolve over a black clear would be.
    """
    p = wp.tid()
    x = p % width
    t = p // width
    y = t % height
    v = t // height
    sw = width * k
    sh = height * k
    acc = wp.vec4(0.0)
    for dy in range(k):
        row = (v * sh + y * k + dy) * sw + x * k
        for dx in range(k):
            acc = acc + src[row + dx]
    out[p] = acc / float(k * k)
