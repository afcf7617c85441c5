"""Where the speed suite's host time goes (issue 17): one timed fresh run of the paper workload
(`bench.suite_speed`'s `_timed_fresh_run`), with
  - every wp.launch counted and its host time summed (the Python side of a launch: argument
    packing and the driver call; on CUDA the kernel itself runs asynchronously),
  - every read-back (wp.array.numpy) counted and timed (a read-back waits for the stream),
  - optionally (PROFILE=1) under cProfile, the top functions by own time.
usage: [ENGINE=opengl] [PROFILE=1] python prof_gpu.py DEVICE [RESOLUTION] [STEPS]"""
import collections, cProfile, os, pstats, sys, time
from dataclasses import replace

import warp as wp

from warptex import bench

device = sys.argv[1]
size = bench.SIZES["paper"]
if len(sys.argv) > 2:
    size = replace(size, resolution=int(sys.argv[2]))
if len(sys.argv) > 3:
    size = replace(size, steps=int(sys.argv[3]))

launches = collections.Counter()
launch_s = collections.Counter()
reads = {"n": 0, "s": 0.0}
_launch, _numpy = wp.launch, wp.array.numpy


def launch(kernel, *a, **k):
    t = time.perf_counter()
    out = _launch(kernel, *a, **k)
    key = getattr(kernel, "key", str(kernel))
    launches[key] += 1
    launch_s[key] += time.perf_counter() - t
    return out


def numpy(self):
    t = time.perf_counter()
    out = _numpy(self)
    reads["n"] += 1
    reads["s"] += time.perf_counter() - t
    return out


orig = bench._timed_fresh_run


def timed(*a, **k):
    # suite_speed has already run its 2-step warm-up (kernel compilation) by the first call.
    wp.launch, wp.array.numpy = launch, numpy
    pr = cProfile.Profile() if os.environ.get("PROFILE") else None
    t = time.perf_counter()
    if pr:
        pr.enable()
    out = orig(*a, **k)
    if pr:
        pr.disable()
    wall = time.perf_counter() - t
    wp.launch, wp.array.numpy = _launch, _numpy
    n, s = sum(launches.values()), sum(launch_s.values())
    print(f"fresh run {wall:.2f} s on {device}; {n} launches, {s:.2f} s of host time in wp.launch "
          f"({1e6 * s / max(n, 1):.1f} us each); {reads['n']} read-backs, {reads['s']:.2f} s in them")
    print("launches by kernel (count, host s):")
    for key, c in launches.most_common(25):
        print(f"  {c:7d} {launch_s[key]:7.3f}  {key}")
    if pr:
        st = pstats.Stats(pr)
        st.sort_stats("tottime").print_stats(35)
        st.sort_stats("cumtime").print_stats(45)
    raise SystemExit(0)


bench._timed_fresh_run = timed
bench.suite_speed(size, device, repeats=1, with_flip=False, engine=os.environ.get("ENGINE", "warp"))
