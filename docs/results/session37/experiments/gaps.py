"""Host gaps of a fresh paper-size run (issue 17): the GPU idles from the return of each blocking call
(a read-back, a synchronize) until the host submits the next GPU work. No sync is added: every
blocking call and every submission is timestamped; each gap is charged to the code that blocks and
to the warptex line that then runs on the host. usage: python gaps.py DEVICE [RES] [STEPS]"""
import collections, sys, time, traceback, json
from dataclasses import replace
import warp as wp
from warptex import bench

device = sys.argv[1]
size = bench.SIZES["paper"]
if len(sys.argv) > 2: size = replace(size, resolution=int(sys.argv[2]))
if len(sys.argv) > 3: size = replace(size, steps=int(sys.argv[3]))
events = []  # (t, kind, site)
on = [False]
def site(depth=3):
    st = traceback.extract_stack()[:-2]
    names = [f"{f.filename.split('/warptex/')[-1]}:{f.lineno}:{f.name}" for f in st if "/warptex/" in f.filename and "bench.py" not in f.filename]
    return " < ".join(reversed(names[-depth:])) if names else "?"
def wrap_block(owner, name):
    fn = getattr(owner, name)
    def w(*a, **k):
        out = fn(*a, **k)
        if on[0]: events.append((time.perf_counter(), "block", site()))
        return out
    setattr(owner, name, w)
def wrap_submit(owner, name):
    fn = getattr(owner, name)
    def w(*a, **k):
        if on[0]: events.append((time.perf_counter(), "submit", site(2)))
        return fn(*a, **k)
    setattr(owner, name, w)
wrap_block(wp.array, "numpy")
wrap_block(wp, "synchronize_device")
wrap_block(wp, "synchronize")
for n in ("launch", "copy", "zeros", "full", "empty", "clone", "zeros_like"):
    wrap_submit(wp, n)
wrap_submit(wp.array, "fill_")
wrap_submit(wp.array, "zero_")
wrap_submit(wp.array, "assign")
orig = bench._timed_fresh_run
def timed(*a, **k):
    events.clear(); on[0] = True
    t0 = time.perf_counter()
    out = orig(*a, **k)
    t1 = time.perf_counter(); on[0] = False
    gaps = collections.Counter(); cnt = collections.Counter(); total = 0.0
    first_step = None
    for i, (t, kind, s) in enumerate(events):
        if kind != "block": continue
        nxt = next((e for e in events[i + 1:] if e[1] == "submit"), None)
        if nxt is None: continue
        g = nxt[0] - t
        key = f"{s}  ->  {nxt[2]}"
        gaps[key] += g; cnt[key] += 1; total += g
    print(f"wall {t1 - t0:.3f} s; host gaps after blocking calls {total:.3f} s in {sum(cnt.values())} gaps")
    for k, g in gaps.most_common(40):
        print(f"{g * 1e3:9.1f} ms x{cnt[k]:4d}  {k}")
    return out
bench._timed_fresh_run = timed
rows, _ = bench.suite_speed(size, device, repeats=2, with_flip=False)
r = rows[0]
print(json.dumps({k: r.get(k) for k in ("wall_s", "wall_runs_s", "peak_gpu_bytes", "train_psnr_masked", "stage_gpu_ms")}))
