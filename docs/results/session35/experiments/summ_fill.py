"""Session 35: quick fits with an override (logs/LOG.jsonl from hal.py) against the defaults: the
standard corruption's three draws against `logs/hue05.jsonl` and `final.jsonl`'s unshifted runs
(the same draws; torus and vase from hue05), half of each of 12 views hallucinated against
`logs/hal12.jsonl`, and multiphase's lead over session 34's plain on the latter.
usage: summ_fill.py LOG"""
import glob, json, os, sys
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
logs = os.path.join(here, "logs")


def rows(name):
    return [json.loads(l) for l in open(os.path.join(logs, name)) if l.startswith("{")]


std = {}
for r in rows("hue05.jsonl") + rows("final.jsonl"):
    if r["mode"] == "unshifted":
        std[(r["asset"], r["draw"])] = r["train"]
hal = {(r["asset"], r["mode"]): r["train"] for r in rows("hal12.jsonl")}
plain = {}
for p in glob.glob(os.path.join(here, "../../session34/experiments/logs/hal12/*")) + \
        glob.glob(os.path.join(here, "../../session34/experiments/logs/paste12/*")):
    for l in open(p):
        if l.startswith("{"):
            r = json.loads(l)
            if r["method"] == "plain":
                plain[(r["asset"], r["mode"])] = r["train"]
new = rows(sys.argv[1] + ".jsonl")
for asset in sorted({r["asset"] for r in new}):
    s = [r for r in new if r["asset"] == asset and r["job"] == "std"]
    if s:
        a = np.mean([r["train"] for r in s]); b = np.mean([std[(asset, r["draw"])] for r in s])
        print(f"{asset:>13} std   {b:7.3f} -> {a:7.3f} ({a - b:+.3f}, {len(s)} draws)")
    for r in new:
        if r["asset"] == asset and r["job"] == "hal":
            k = (asset, r["mode"])
            print(f"{asset:>13} {r['mode']:5} {hal[k]:7.3f} -> {r['train']:7.3f} ({r['train'] - hal[k]:+.3f}); "
                  f"over plain {hal[k] - plain[k]:+.2f} -> {r['train'] - plain[k]:+.2f}")
