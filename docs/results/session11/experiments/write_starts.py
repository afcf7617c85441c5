import json
R = "/work/main/docs/results/session11/"; S10 = "/work/main/docs/results/session10/"
def rows(f):
    s = json.load(open(f))["suites"]
    return {(k.split(":")[-1].split("/")[-1], r["method"]): r for k, v in s.items() for r in v["rows"]}
new, old = rows(R + "starts.json"), rows(S10 + "starts.json")
assets = sorted({k[0] for k in new}, key=lambda a: ["default", "spot.obj", "Suzanne.gltf"].index(a))
P = lambda d, a, m: d[(a, m)]["train_psnr_masked"]
def cell(d, a, start, res):
    s = P(d, a, start); r = P(d, a, res)
    return f"{'inf' if s is None or s == float('inf') else f'{s:.2f}'} -> {r:.2f}"
lines = ["| start | bundled | Spot | Suzanne |", "| --- | --- | --- | --- |"]
for label, st, res in (("`--init asset` (the true texture)", "start: asset", "multiphase from asset"),
                       ("`--init flat` (0.5)", "start: flat", "multiphase from flat"),
                       ("`--init backproject`", "start: backproject", "multiphase from backproject")):
    lines.append(f"| {label} | " + " | ".join(cell(new, a, st, res) for a in assets) + " |")
for px in (2, 4):
    m = f"multiphase from asset, rigid {px} px only"
    lines.append(f"| `--init asset`, views rendered {px} px off only (recovery) | " + " | ".join(
        f"inf -> {P(new, a, m):.2f} ({100 * new[(a, m)]['grid_recovery']:.0f}%)" for a in assets) + " |")
print("\n".join(lines))
for a in assets:
    print(a, {m: (round(P(old, a, m), 2), round(P(new, a, m), 2), round(new[(a, m)]["train_ssim_masked"], 4)) for (aa, m) in new if aa == a and not m.startswith("start")})
