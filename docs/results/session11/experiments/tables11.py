import json, sys
R = "/work/main/docs/results/session11/"
S10 = "/work/main/docs/results/session10/"
def rows(f):
    s = json.load(open(f))["suites"]
    return {r["method"]: r for v in s.values() for r in v["rows"]}
names = (("bundled", "bundled"), ("Spot", "spot"), ("Suzanne", "suzanne"))
new = {a: rows(R + f"misalign_{f}.json") for a, f in names}
old = {a: rows(S10 + f"misalign_{f}.json") for a, f in names}
P = lambda d, k: d[k]["train_psnr_masked"]
print("| misalignment | bundled | recovered | Spot | recovered | Suzanne | recovered |")
print("| --- | --- | --- | --- | --- | --- | --- |")
line = "| none (clean targets) |"
for a in new:
    line += f" – / {P(new[a], 'multiphase, clean targets'):.2f} | – |"
print(line)
label = {"elastic": "elastic", "rigid": "shifted", "zoom": "zoomed", "roll": "turned"}
for kind in label:
    for px in (2, 4, 8):
        line = f"| {label[kind]} {px} px |"
        for a in new:
            u = new[a][f"uncertainty, {kind} {px} px"]; m = new[a][f"multiphase, {kind} {px} px"]
            line += f" {u['train_psnr_masked']:.2f} / {m['train_psnr_masked']:.2f} | {100*m['grid_recovery']:.0f}% |"
        print(line)
print()
print("multiphase train, session 10 -> 11; recovery")
for kind in label:
    for px in (2, 4, 8):
        k = f"multiphase, {kind} {px} px"
        print(f"{kind:8s} {px}", "  ".join(f"{P(old[a], k):6.2f} -> {P(new[a], k):6.2f} ({P(new[a], k) - P(old[a], k):+.2f}; {100*old[a][k]['grid_recovery']:.0f}->{100*new[a][k]['grid_recovery']:.0f}%)" for a in new))
print("clean", [(round(P(old[a], "multiphase, clean targets"), 2), round(P(new[a], "multiphase, clean targets"), 2)) for a in new])
print("uncertainty rows max |diff|:", max(abs(P(old[a], f"uncertainty, {k} {p} px") - P(new[a], f"uncertainty, {k} {p} px")) for a in new for k in label for p in (2, 4, 8)))
gain = [P(new[a], f"multiphase, {k} {px} px") - P(new[a], f"uncertainty, {k} {px} px") for k in label for a in new for px in (4, 8)]
print("multiphase - uncertainty at 4/8 px: min %.2f max %.2f" % (min(gain), max(gain)))
for a in new:
    print(a, "held-out 4px", {k: round(new[a][f"multiphase, {k} 4 px"]["heldout_psnr_masked"], 2) for k in label})
