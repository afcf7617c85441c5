"""Where a GPU run's time goes: per-stage kernel times from Warp's CUDA activity timing, a model of
the bytes each stage must move, the achieved bandwidth against the card's, and the mempool peak.

Used by `warptex bench --suite speed` (issue 6). The byte model counts what a stage must read and
write at least once per step (float32 buffers, the G-buffer of covered pixels, the texels); caches
and atomics' extra traffic are not in it, so the achieved figure is a lower bound.
"""
from __future__ import annotations

import ctypes
import time
from collections import defaultdict
from dataclasses import dataclass

import warp as wp

# Kernel (or activity) name prefixes -> stage. Activity names look like
# "forward kernel scatter_response_8f80a4fb", "memcpy DtoD", "memset".
STAGE_OF = (
    ("shade", "render"), ("build_mip_level", "render"), ("clamp_rgb", "render"), ("downsample_box", "render"),
    ("memcpy DtoD", "render"),
    ("pixel_loss", "loss"), ("view_sums", "loss"),
    ("scatter_response", "scatter"), ("scatter_footprints", "scatter"), ("perturbation_mip_level", "scatter"),
    ("accumulate_down", "scatter"), ("gather_gradient", "scatter"), ("memset", "scatter"),
    ("scatter_sampled", "scatter"), ("gather_sampled", "scatter"),  # the sampled estimator's
    ("blur_axis_masked", "scatter"),  # the texture gradient's blur (texture_gradient_blur), before "blur_axis"
    ("view_error_histogram", "loss"), ("colour_moments", "loss"),  # the refits every colour_every steps
    ("perturb", "perturb"), ("adam_step", "adam"),
    ("grid_", "grid"), ("laplacian_smoothness", "grid"), ("warp_targets", "grid"), ("multiply", "grid"),
    ("blur_axis", "grid"), ("move_field", "grid"),  # the coarse levels' blur; recentring's uncertainty move
)
STAGES = ("render", "loss", "scatter", "perturb", "adam", "grid", "setup")

# Datasheet memory bandwidth (TB/s) by device name fragment; other cards get the measured copy rate.
DATASHEET_TBPS = (("H200", 4.8), ("H100 80GB HBM3", 3.35), ("H100 NVL", 3.9), ("H100 PCIe", 2.0),
                  ("A100-SXM4-80GB", 2.04), ("A100-SXM4-40GB", 1.56), ("A100 80GB PCIe", 1.94),
                  ("RTX 4090", 1.01), ("L40S", 0.86))


def stage_of(activity: str) -> str:
    # Kernels made by a factory carry its name: "make_shade_kernel__locals__shade_<hash>".
    name = activity.removeprefix("forward kernel ").split("__locals__")[-1]
    for prefix, stage in STAGE_OF:  # first match: "perturbation_mip_level" before "perturb"
        if name.startswith(prefix):
            return stage
    return "setup"  # rasterization, G-buffer, uploads, checks, read-backs


def datasheet_bandwidth(device) -> float | None:
    name = wp.get_device(device).name
    for fragment, tbps in DATASHEET_TBPS:
        if fragment in name:
            return tbps * 1e12
    return None


def copy_bandwidth(device, nbytes: int = 1 << 30, repeats: int = 5) -> float:
    """Measured device-to-device copy rate (bytes read + written per second)."""
    n = nbytes // 4
    a = wp.zeros(n, dtype=float, device=device)
    b = wp.empty(n, dtype=float, device=device)
    wp.copy(b, a)
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    for _ in range(repeats):
        wp.copy(b, a)
    wp.synchronize_device(device)
    return 2 * nbytes * repeats / (time.perf_counter() - t0)


def reset_peak_memory(device) -> bool:
    """Reset the CUDA mempool's used-memory high-water mark (so a peak belongs to one run).
    Warp has no call for it; the driver's cuMemPoolSetAttribute(USED_MEM_HIGH = 8) does."""
    d = wp.get_device(device)
    if not d.is_cuda:
        return False
    try:
        cuda = ctypes.CDLL("libcuda.so.1")
        dev = ctypes.c_int()
        pool = ctypes.c_void_p()
        if cuda.cuDeviceGet(ctypes.byref(dev), d.ordinal) != 0:
            return False
        if cuda.cuDeviceGetMemPool(ctypes.byref(pool), dev) != 0:
            return False
        zero = ctypes.c_uint64(0)
        return cuda.cuMemPoolSetAttribute(pool, 8, ctypes.byref(zero)) == 0
    except (OSError, AttributeError):
        return False


def peak_memory(device) -> int | None:
    d = wp.get_device(device)
    if not d.is_cuda or not d.is_mempool_supported:
        return None
    return int(wp.get_mempool_used_mem_high(d))


@dataclass
class Workload:
    """What one optimization step touches (for the byte model)."""

    pixels: int  # V*H*W
    covered: int  # pixels on a textured surface
    weighted: int  # covered pixels with a non-zero target weight
    map_floats: int  # level-0 floats of the optimized map(s)
    mip_floats: int  # all levels
    sampled_floats: int  # level-0 floats of every map the engine samples (for reference)
    renders_per_step: int = 2
    uncertainty: bool = True


def bytes_per_step(w: Workload) -> dict[str, float]:
    """Minimum bytes each stage moves in one texture-phase step (float32)."""
    # Render: material id of every pixel, position + normal + uv + footprint (48 B) and the
    # cached roughness / metallic samples (8 B) of covered ones, rgba out; the optimized map's
    # texels read once, copied in and its mips rebuilt.
    render_one = 4 * w.pixels + 56 * w.covered + 16 * w.pixels + 4 * w.map_floats \
        + 8 * w.map_floats + 4 * (w.map_floats + 2 * (w.mip_floats - w.map_floats))
    # Loss (fused with the uncertainty's Adam): weight of every pixel and d out; for weighted
    # pixels two renders, the warped target, s and its two moments in, s and moments out.
    loss = 8 * w.pixels + (16 + 16 + 12 + (24 if w.uncertainty else 0)) * w.weighted
    # Scatter: per covered pixel its footprint entry (pixel index + 4 targets) and d_p, ~4
    # atomics (read + write) per weighted one; the gather reads the pyramids once and writes
    # the gradient.
    scatter = 24 * w.covered + 32 * w.weighted + 4 * (2 * w.mip_floats + 2 * w.map_floats)
    return {"render": w.renders_per_step * render_one, "loss": loss, "scatter": scatter,
            "perturb": 8 * w.map_floats, "adam": 28 * w.map_floats}


def stage_times(run, device) -> tuple[float, dict[str, float], dict[str, tuple[int, float]]]:
    """Run `run()` under Warp's CUDA activity timing: (wall s, GPU ms per stage, per activity
    (count, ms)). On the CPU backend the per-stage dict is empty."""
    is_cuda = wp.get_device(device).is_cuda
    if is_cuda:
        wp.timing_begin(cuda_filter=wp.TIMING_ALL)
    t0 = time.perf_counter()
    run()
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    stages: dict[str, float] = defaultdict(float)
    activities: dict[str, list] = defaultdict(lambda: [0, 0.0])
    if is_cuda:
        for r in wp.timing_end():
            stages[stage_of(r.name)] += r.elapsed
            activities[r.name][0] += 1
            activities[r.name][1] += r.elapsed
    return wall, dict(stages), {k: (v[0], v[1]) for k, v in activities.items()}


def bandwidth_table(stage_ms: dict[str, float], steps: int, model: dict[str, float], peak: float | None,
                    copy_rate: float | None) -> str:
    """Markdown: per stage the GPU ms per step, the modelled GB per step and the achieved rate."""
    ref = peak or copy_rate
    head = "| stage | GPU ms per step | model GB per step | achieved GB/s | of peak |"
    lines = [head, "|---|---|---|---|---|"]
    total_ms = sum(stage_ms.values())
    for stage in STAGES:
        ms = stage_ms.get(stage, 0.0)
        if ms == 0.0:
            continue
        per_step = ms / steps
        gb = model.get(stage)
        if gb is None:
            lines.append(f"| {stage} | {per_step:.3f} | – | – | – |")
            continue
        rate = gb / (per_step * 1e-3)
        share = f"{rate / ref:.0%}" if ref else "–"
        lines.append(f"| {stage} | {per_step:.3f} | {gb / 1e9:.3f} | {rate / 1e9:.0f} | {share} |")
    lines.append(f"| all | {total_ms / steps:.3f} | | | |")
    return "\n".join(lines)


__all__ = ["STAGES", "Workload", "bytes_per_step", "stage_times", "bandwidth_table", "reset_peak_memory",
           "peak_memory", "copy_bandwidth", "datasheet_bandwidth", "stage_of"]
