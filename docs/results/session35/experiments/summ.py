"""Session 35: the quick cast cases (session 33's cast_oracle.py) of logs/LOG.jsonl against
session 34's logs/casts/ (the same code without the change): mean train PSNR of three draws per
asset, kind and mode, and each cast's cost against its asset's unshifted run.
usage: summ.py LOG"""
import glob, json, os, sys
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))


def load(paths):
    out = {}
    for p in paths:
        for line in open(p):
            if line.startswith("{"):
                r = json.loads(line)
                key = (r["asset"][-12:], "std" if r.get("mode", "unshifted") == "unshifted" or "corrupt" in r else r["kind"])
                out.setdefault(key, {})[r["draw"]] = r["train"]
    return out


before = load(glob.glob(os.path.join(here, "../../session34/experiments/logs/casts/*.jsonl")))
after = load([os.path.join(here, "logs", sys.argv[1] + ".jsonl")])
for key in sorted(after):
    a = after[key]
    b = before.get(key, {})
    mb, ma = np.mean([b[d] for d in sorted(a) if d in b]) if b else np.nan, np.mean(list(a.values()))
    cost = ""
    if key[1] != "std" and (key[0], "std") in after and (key[0], "std") in before:
        sa, sb = np.mean(list(after[(key[0], "std")].values())), np.mean(list(before[(key[0], "std")].values()))
        cost = f"cost {sb - mb:+.2f} -> {sa - ma:+.2f}"
    print(f"{key[0]:>13} {key[1]:>13}  {mb:7.3f} -> {ma:7.3f} ({ma - mb:+.3f}; draws {len(a)})  {cost}")
