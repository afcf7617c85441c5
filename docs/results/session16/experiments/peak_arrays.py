"""Every Warp array (>= 64 KiB) alive at the peak of the speed suite's first timed run, by the line that
allocated it (CPU backend). usage: PYTHONPATH=... python peak_arrays.py RESOLUTION STEPS
(the paper workload with RESOLUTION^2 views; session 16: 256 12)."""
import weakref, traceback, collections, sys, time
import numpy as np
import warp as wp
from warp._src import types as wt
live = {}; peak = [0, None]; cur = [0]
orig_init = wt.array.__init__
def site():
    for fr in reversed(traceback.extract_stack()[:-2]):
        if "/warptex/" in fr.filename or "/main/kernels" in fr.filename:
            return f"{fr.filename.split('/warptex/')[-1]}:{fr.lineno} {fr.name}"
    return "?"
def init(self, *a, **k):
    orig_init(self, *a, **k)
    try:
        if getattr(self, "deleter", None) is None or self.ptr is None: return
        nbytes = int(self.capacity)
    except Exception: return
    if nbytes < 1 << 16: return
    key = id(self); live[key] = (nbytes, site()); cur[0] += nbytes
    if cur[0] > peak[0]:
        peak[0] = cur[0]; peak[1] = dict(live); peak.append(traceback.format_stack(limit=14))
    def fin(key=key, n=nbytes):
        if key in live: del live[key]; cur[0] -= n
    weakref.finalize(self, fin)
wt.array.__init__ = init
from warptex import bench
from dataclasses import replace
from warptex import bench
R = int(sys.argv[1]); steps = int(sys.argv[2])
size = replace(bench.SIZES["paper"], resolution=R, steps=steps)
orig = bench._timed_fresh_run
def timed(*a, **k):
    peak[0] = cur[0]; peak[1] = dict(live)
    before = dict(live)
    out = orig(*a, **k)
    P = 36 * R * R
    print(f"alive before the run {sum(n for n,_ in before.values())/P:.1f} B/px; peak {peak[0]/2**20:.0f} MiB = {peak[0]/P:.1f} bytes/pixel")
    agg = collections.Counter(); cnt = collections.Counter()
    for key, (n, s) in peak[1].items(): agg[("pre " if key in before else "") + s] += n; cnt[("pre " if key in before else "") + s] += 1
    for s, n in agg.most_common(45): print(f"{n/P:7.1f} B/px {n/2**20:8.1f} MiB x{cnt[s]:3d} {s}")
    print("".join(l for l in peak[-1] if "warptex" in l))
    raise SystemExit
bench._timed_fresh_run = timed
bench.suite_speed(size, "cpu", repeats=1, with_flip=False)
