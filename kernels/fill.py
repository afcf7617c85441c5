"""The untrusted fill's interpolation on the device (warptex/untrusted.py): target texels take
the mean of their known 8 neighbours ring by ring inward, then Jacobi steps of the Laplace
equation with the sources as boundary. numpy reference: untrusted.fill_from_sources (wrap
addressing, the same neighbour order). Texel t of a material is element (offset + t) * C + c of
the map, as in textures.MapLayout."""
import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def wrap(a: int, n: int):
    return ((a % n) + n) % n


@wp.func
def known_mean(data: wp.array(dtype=float), known: wp.array(dtype=wp.uint8), offset: int, y: int, x: int,
               width: int, height: int, channels: int, c: int):
    """(sum, count) of channel c over the known ones of texel (y, x)'s 8 neighbours (wrap
    addressing; fill_from_sources' order: rows above to below, left to right)."""
    total = float(0.0)
    count = float(0.0)
    for dy in range(-1, 2):
        for dx in range(-1, 2):
            if dy != 0 or dx != 0:
                nb = offset + wrap(y + dy, height) * width + wrap(x + dx, width)
                if known[nb] != wp.uint8(0):
                    total = total + data[nb * channels + c]
                    count = count + 1.0
    return wp.vec2(total, count)


@wp.kernel(enable_backward=False)
def fill_ring(
    targets: wp.array(dtype=wp.int32),  # [k] the material's target texels (local index y * width + x)
    offset: int,  # the material's first texel in the map
    width: int,
    height: int,
    channels: int,
    known: wp.array(dtype=wp.uint8),  # [n] 1 on sources and the targets filled so far
    known_next: wp.array(dtype=wp.uint8),  # [n] out: known after this ring (equal to `known` elsewhere)
    data: wp.array(dtype=float),  # [n * C] in/out: the map
    filled: wp.array(dtype=wp.int32),  # [1] in/out: targets this ring filled
):
    """One ring: each target not yet known with any known neighbour takes their mean. A target
    written here is unknown in `known`, so no thread of this ring reads it. dim = k."""
    k = wp.tid()
    t = int(targets[k])
    g = offset + t
    if known[g] != wp.uint8(0):
        known_next[g] = wp.uint8(1)
        return
    y = t // width
    x = t - y * width
    count = float(0.0)
    for c in range(channels):
        mean = known_mean(data, known, offset, y, x, width, height, channels, c)
        count = mean[1]
        if count > 0.0:
            data[g * channels + c] = mean[0] / count
    if count > 0.0:
        known_next[g] = wp.uint8(1)
        wp.atomic_add(filled, 0, 1)
    else:
        known_next[g] = wp.uint8(0)


@wp.kernel(enable_backward=False)
def fill_jacobi(
    targets: wp.array(dtype=wp.int32),  # [k] local target texels
    offset: int,
    width: int,
    height: int,
    channels: int,
    known: wp.array(dtype=wp.uint8),  # [n] after the rings: sources and filled targets
    src: wp.array(dtype=float),  # [n * C] the map before this step
    dst: wp.array(dtype=float),  # [n * C] out on the filled targets (equal to src elsewhere)
):
    """One Jacobi step over the filled targets: the mean of their known neighbours in `src`.
    Targets the rings never reached are not known and keep their value. dim = k."""
    k = wp.tid()
    t = int(targets[k])
    g = offset + t
    if known[g] == wp.uint8(0):
        return
    y = t // width
    x = t - y * width
    for c in range(channels):
        mean = known_mean(src, known, offset, y, x, width, height, channels, c)
        dst[g * channels + c] = mean[0] / wp.max(mean[1], 1.0)


@wp.kernel(enable_backward=False)
def fill_sources(
    seen: wp.array(dtype=wp.uint8),  # [n]
    target: wp.array(dtype=wp.uint8),  # [n] the opened untrusted mask
    known: wp.array(dtype=wp.uint8),  # [n] out: seen and not a target
):
    """dim = n."""
    i = wp.tid()
    known[i] = wp.uint8(0)
    if seen[i] != wp.uint8(0) and target[i] == wp.uint8(0):
        known[i] = wp.uint8(1)
