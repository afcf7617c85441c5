import json, glob, os
L = os.path.join(os.path.dirname(os.path.abspath(__file__)), "logs/casts")
F = "/work/main/docs/results/session33/experiments/logs/fix"
def mean(path):
    rows = [json.loads(l) for l in open(path)] if os.path.exists(path) else []
    return (sum(r["train"] for r in rows) / len(rows), max(r["tint"] for r in rows), len(rows)) if rows else (None, None, 0)
for a, short in [("default", "default"), ("spot.obj", "spot"), ("Suzanne.gltf", "suz")]:
    un_new = mean(f"{L}/{a}_hue_unshifted.jsonl")[0]
    un_old = mean(f"{F}/cast_{short}_unshifted.jsonl")[0]
    print(a, "unshifted old %.3f new %s" % (un_old, un_new))
    for k, kk in [("hue", "hue"), ("exposure", "exposure"), ("white_balance", "wb"), ("mixed", "mixed")]:
        n, tn, c = mean(f"{L}/{a}_{k}_default.jsonl")
        o, to, _ = mean(f"{F}/cast_{short}_{kk}.jsonl")
        if n is None: continue
        base_new = un_new if un_new is not None else un_old
        print(f"  {k:14s} cost old {un_old - o:.2f} (tint {to})  new {base_new - n:.2f} (tint {tn}, n={c})")
