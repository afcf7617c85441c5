"""Session 36: the casts' cost at 24 x 512^2 from cmp_fix.py's job logs (JSON lines in the
tarballs' job*.txt): per asset and cast, the mean train PSNR over the draws, the cost against the
same draws uncast, and the largest tint. usage: summ_casts.py DIR..."""
import glob, json, sys
from collections import defaultdict

runs = defaultdict(list)
for d in sys.argv[1:]:
    for f in sorted(glob.glob(f"{d}/job*.txt")):
        for line in open(f):
            if line.startswith("{"):
                r = json.loads(line)
                runs[(r["asset"], r.get("cast") or "none")].append(r)
for asset in sorted({a for a, _ in runs}):
    base = runs.get((asset, "none"))
    mean = lambda rs: sum(r["train"] for r in rs) / len(rs)
    for cast in ("none", "hue", "exposure", "white_balance", "mixed"):
        rs = runs.get((asset, cast))
        if not rs:
            continue
        cost = "" if base is None or cast == "none" else f" cost {mean(base) - mean(rs):+.3f}"
        print(f"{asset:14s} {cast:14s} draws {len(rs)} train {mean(rs):.3f}{cost}  tint max {max(r['tint'] for r in rs):.4f}")
