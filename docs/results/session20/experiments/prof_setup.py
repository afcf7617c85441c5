"""Where a fresh paper-size run's time goes, by function (issue 17): the speed suite's workload,
one warm-up, then one timed fresh run with the named functions wrapped (the device synchronized
before and after each, so GPU work is charged to the function that queued it), every read-back
counted with its bytes, and the time of the first step's end.
usage: python prof_setup.py DEVICE [RESOLUTION] [STEPS]"""
import collections, sys, time
from dataclasses import replace

import numpy as np
import warp as wp

import importlib
from warptex import bench
opt, colour, estimator, deformation, eng = (importlib.import_module("warptex." + m) for m in
                                           ("optimize", "colour", "estimator", "deformation", "engine"))

device = sys.argv[1]
size = bench.SIZES["paper"]
if len(sys.argv) > 2:
    size = replace(size, resolution=int(sys.argv[2]))
if len(sys.argv) > 3:
    size = replace(size, steps=int(sys.argv[3]))

spent = collections.Counter()
calls = collections.Counter()
depth = [0]


def wrap(owner, name, label=None):
    fn = getattr(owner, name, None)
    if fn is None:  # a name only the other version has
        return
    label = label or name

    def wrapped(*a, **k):
        outer = depth[0] == 0
        depth[0] += 1
        wp.synchronize_device(device)
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            wp.synchronize_device(device)
            spent[label] += time.perf_counter() - t
            calls[label] += 1
            depth[0] -= 1

    setattr(owner, name, wrapped)


for owner, name in [(opt, "fit_silhouettes"), (opt, "outline_erosions"), (opt, "device_node_weights"), (opt, "node_weights"), (opt, "_render_coverage"),
                    (opt, "_render_alpha"), (opt, "_probe_channels"), (opt, "_step"),
                    (opt._ViewBatch, "__init__"), (opt._ViewBatch, "recentre"), (opt._ViewBatch, "move_cameras"),
                    (opt._ViewBatch, "_outline_mattes"),
                    (deformation.DeformationGrids, "__init__"), (estimator.FiniteDifferenceEstimator, "__init__"),
                    (estimator.PixelLoss, "log_medians"), (colour.ViewColourTransforms, "refit"),
                    (eng.WarpEngine if hasattr(eng, "WarpEngine") else eng.Renderer, "uv_map")]:
    wrap(owner, name, f"{getattr(owner, '__name__', owner)}.{name}")

reads = collections.Counter()
read_s = collections.Counter()
_numpy = wp.array.numpy


def numpy(self):
    t = time.perf_counter()
    out = _numpy(self)
    key = "big" if out.nbytes >= 1 << 24 else "small"
    reads[key] += 1
    read_s[key] += time.perf_counter() - t
    reads[key + "_bytes"] += out.nbytes
    return out


orig = bench._timed_fresh_run
marks = {}


def timed(renderer, cameras, targets, masks, config, start, device_, progress=False):
    wp.array.numpy = numpy
    spent.clear(); calls.clear()  # the warm-up's calls are not the run's
    t0 = time.perf_counter()

    def callback(step, state):
        if step in (0, 119, 159, 399) or step % 100 == 0:
            marks.setdefault(step, time.perf_counter() - t0)

    fresh = type(renderer)(renderer.scene, shader=renderer.shader_name, device=device_, exposure=renderer.exposure,
                           tonemap={v: k for k, v in bench.TONEMAPS.items()}[renderer.tonemap], ldr=renderer.ldr)
    wp.synchronize_device(device_)
    t0 = time.perf_counter()
    opt.optimize(fresh, cameras, targets, masks, config, textures=start, callback=callback)
    wp.synchronize_device(device_)
    wall = time.perf_counter() - t0
    wp.array.numpy = _numpy
    print(f"fresh run {wall:.2f} s on {device_} (functions synchronized)")
    print("step ends at s:", {k: round(v, 3) for k, v in sorted(marks.items())})
    for k, s in spent.most_common():
        print(f"  {calls[k]:5d} {s:8.3f} s  {k}")
    print("read-backs:", dict(reads), {k: round(v, 3) for k, v in read_s.items()})
    raise SystemExit(0)


bench._timed_fresh_run = timed
bench.suite_speed(size, device, repeats=1, with_flip=False)
