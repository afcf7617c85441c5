"""Random texel perturbations for the finite-difference gradient (docs/method.md, step 1-2):
a counter-based Rademacher sign per texel channel and the kernel that adds +-eps * Z to a map.

Z is a pure function of (seed, step, map_id, index), so the scatter regenerates it instead of
storing it, and any run is reproducible from its seed.
"""
import warp as wp

wp.set_module_options({"enable_backward": False})

# murmur3 fmix32 constants and the golden-ratio increment that separates the four counters.
_FMIX_1 = wp.constant(wp.uint32(0x85EBCA6B))
_FMIX_2 = wp.constant(wp.uint32(0xC2B2AE35))
_GOLDEN = wp.constant(wp.uint32(0x9E3779B9))


@wp.func
def fmix32(h: wp.uint32) -> wp.uint32:
    """murmur3 finalizer: a bijection of uint32 with full avalanche (each input bit flips each
    output bit with probability ~1/2), so consecutive counters give independent-looking bits."""
    h = h ^ (h >> wp.uint32(16))
    h = h * _FMIX_1
    h = h ^ (h >> wp.uint32(13))
    h = h * _FMIX_2
    h = h ^ (h >> wp.uint32(16))
    return h


@wp.func
def rademacher(seed: int, step: int, map_id: int, index: int) -> float:
    """+1.0 or -1.0 with probability 1/2, independent across all four counters.

    h = fmix32(fmix32(fmix32(fmix32(seed + G) + step + G) + map_id + G) + index + G), G = 0x9E3779B9,
    uint32 wrap-around arithmetic; the sign is the top bit of h (warptex.reference.gradient has
    the bit-exact numpy twin). Each counter is absorbed through a full fmix32 round so that, e.g.,
    (step, index) and (step + 1, index - 1) never collide the way a plain sum would.
    """
    h = fmix32(wp.uint32(seed) + _GOLDEN)
    h = fmix32(h + wp.uint32(step) + _GOLDEN)
    h = fmix32(h + wp.uint32(map_id) + _GOLDEN)
    h = fmix32(h + wp.uint32(index) + _GOLDEN)
    if (h >> wp.uint32(31)) != wp.uint32(0):
        return 1.0
    return -1.0


@wp.kernel(enable_backward=False)
def perturb(
    texels: wp.array(dtype=float),  # [n] one packed map (MapLayout), level 0
    seed: int,
    step: int,
    map_id: int,
    eps: float,
    sign: float,  # +1.0 for T + eps Z, -1.0 for T - eps Z (central differences)
    out: wp.array(dtype=float),  # [n]
):
    """out[i] = texels[i] + sign * eps * rademacher(seed, step, map_id, i). Launch dim = n.

    Never clamped to the map's valid range: a clamp would make the perturbation one-sided at
    0 and 1, so (I+ - I) / eps would no longer estimate the derivative along Z there.
    """
    i = wp.tid()
    out[i] = texels[i] + sign * eps * rademacher(seed, step, map_id, i)


@wp.kernel(enable_backward=False)
def perturb_channels(
    texels: wp.array(dtype=float),  # [n] one packed map (MapLayout), level 0
    seed: int,
    step: int,
    map_id: int,
    eps: float,
    sign: float,
    channels: int,
    out: wp.array(dtype=float),  # [n]
):
    """out[i] = texels[i] + sign * eps * zeta_c, zeta_c = rademacher(seed, step, map_id, c) with
    c = i % channels: one sign per channel, shared by every texel (the sampled estimator,
    kernels/sampled.py). Launch dim = n. Not clamped, as `perturb`."""
    i = wp.tid()
    out[i] = texels[i] + sign * eps * rademacher(seed, step, map_id, i % channels)
