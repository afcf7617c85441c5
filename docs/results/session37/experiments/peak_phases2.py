"""Peak of live Warp arrays (>= 64 KiB) per optimizer site (the optimize.py line on the stack),
split into per-pixel (nbytes a multiple of P) and the rest; the paper workload at RES^2 views."""
import weakref, traceback, collections, sys
import warp as wp
from warp._src import types as wt
live = {}; cur = [0]; peaks = {}
orig_init = wt.array.__init__
def sites():
    st = traceback.extract_stack()[:-2]
    opt = "?"; leaf = "?"
    chain = [f"{fr.lineno}:{fr.name}" for fr in st if fr.filename.endswith("/warptex/optimize.py") or fr.filename.endswith("/warptex/untrusted.py") or fr.filename.endswith("/warptex/deformation.py")]
    opt = " > ".join(chain[-4:]) if chain else "?"
    for fr in reversed(st):
        if "/warptex/" in fr.filename: leaf = f"{fr.filename.split('/warptex/')[-1]}:{fr.lineno} {fr.name}"; break
    return opt, leaf
def init(self, *a, **k):
    orig_init(self, *a, **k)
    try:
        if getattr(self, "deleter", None) is None or self.ptr is None: return
        n = int(self.capacity)
    except Exception: return
    if n < 1 << 16: return
    opt, leaf = sites()
    key = id(self); live[key] = (n, leaf); cur[0] += n
    if opt not in peaks or cur[0] > peaks[opt][0]:
        peaks[opt] = (cur[0], dict(live))
    def fin(key=key, n=n):
        if key in live: del live[key]; cur[0] -= n
    weakref.finalize(self, fin)
wt.array.__init__ = init
from dataclasses import replace
from warptex import bench
R = int(sys.argv[1]); steps = int(sys.argv[2]); P = 36 * R * R
size = replace(bench.SIZES["paper"], resolution=R, steps=steps)
orig = bench._timed_fresh_run
def timed(*a, **k):
    peaks.clear(); before = dict(live)
    out = orig(*a, **k)
    top = sorted(peaks.items(), key=lambda kv: -kv[1][0])[:6]
    for opt, (tot, snap) in top:
        pix = sum(n for n, _ in snap.values() if n % P == 0)
        print(f"== {opt}: {tot/2**20:.0f} MiB; per-pixel {pix/P:.1f} B/px, other {(tot-pix)/2**20:.0f} MiB")
        agg = collections.Counter()
        for key, (n, s) in snap.items():
            agg[("pre " if key in before else "") + s + (" [px]" if n % P == 0 else "")] += n
        for s, n in agg.most_common(30):
            print(f"   {n/P:6.1f} B/px {n/2**20:7.1f} MiB {s}")
    raise SystemExit
bench._timed_fresh_run = timed
bench.suite_speed(size, "cpu", repeats=1, with_flip=False)
