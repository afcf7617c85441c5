"""Point 1's rate sweep from the per-setting JSON lines (quick_std.py): per asset, the mean train
PSNR over the draws of the defaults and of each setting, and the defaults' gap to the best.
usage: summarize.py DIR...   (files sw_<setting>_<asset>.jsonl)"""
import collections, glob, json, os, sys

runs = collections.defaultdict(dict)
for d in sys.argv[1:]:
    for f in glob.glob(os.path.join(d, "sw_*.jsonl")):
        name = os.path.basename(f)[3:-6]
        setting, asset = name.rsplit("_", 1)
        rows = [json.loads(l) for l in open(f) if l.startswith("{")]
        if rows:
            runs[asset][setting] = [r["train"] for r in rows]
for asset, settings in sorted(runs.items()):
    full = max(len(v) for v in settings.values())
    settings = {s: v for s, v in settings.items() if len(v) == full}  # a setting cut short is left out
    means = {s: sum(v) / len(v) for s, v in settings.items()}
    if len(means) < 2 or "def" not in means:
        print(f"{asset:8s} incomplete: {sorted(means)}")
        continue
    best = max((s for s in means if s != "def"), key=means.get)
    print(f"{asset:8s} defaults {means.get('def', float('nan')):.2f} {settings.get('def')}  best {best} "
          f"{means[best]:.2f} {settings[best]}  gap {means[best] - means.get('def', float('nan')):+.2f}  "
          f"({len(means)} settings, {full} draws)")
    print("         " + "  ".join(f"{s} {m:.2f}" for s, m in sorted(means.items())))
