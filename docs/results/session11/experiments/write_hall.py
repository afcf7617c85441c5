import json
R = "/work/main/docs/results/session11/"; S9 = "/work/main/docs/results/session9/"
def rows(fs):
    out = {}
    for f in fs:
        s = json.load(open(f))["suites"]
        for k, v in s.items():
            for r in v["rows"]:
                out[(k.split(":")[-1].split("/")[-1], r["method"])] = r
    return out
new = rows([R + "hallucinate_bs.json", R + "hallucinate_suzanne.json"])
old = rows([S9 + "hallucinate_bs.json", S9 + "hallucinate_suzanne.json"])
assets = ["default", "spot.obj", "Suzanne.gltf"]
P = lambda d, a, m: d[(a, m)]["train_psnr_masked"]
lines = ["| hallucinated | bundled: plain / uncertainty / multiphase / quartile | Spot: plain / uncertainty / multiphase / quartile | Suzanne: plain / uncertainty / multiphase / quartile |",
         "| --- | --- | --- | --- |",
         "| none (clean, multiphase) | " + " | ".join(f"{P(new, a, 'multiphase, clean targets'):.2f}" for a in assets) + " |"]
meth = ("plain", "uncertainty", "multiphase", "multiphase, inlier quantile 0.25")
for mode in ("box", "paste"):
    for f in (10, 30, 50):
        lines.append(f"| {mode} {f}% | " + " | ".join(" / ".join(f"{P(new, a, f'{m}, {mode} {f}%'):.2f}" for m in meth) for a in assets) + " |")
print("\n".join(lines))
d = [P(new, a, f"multiphase, {mo} {f}%") - P(old, a, f"multiphase, {mo} {f}%") for a in assets for mo in ("box", "paste") for f in (10, 30, 50)]
dq = [P(new, a, f"multiphase, inlier quantile 0.25, {mo} {f}%") - P(old, a, f"multiphase, inlier quantile 0.25, {mo} {f}%") for a in assets for mo in ("box", "paste") for f in (10, 30, 50)]
dp = [P(new, a, f"{m}, {mo} {f}%") - P(old, a, f"{m}, {mo} {f}%") for a in assets for m in ("plain", "uncertainty") for mo in ("box", "paste") for f in (10, 30, 50)]
print("multiphase vs s9: %+.2f..%+.2f; quartile %+.2f..%+.2f; plain/unc max |d| %.3f" % (min(d), max(d), min(dq), max(dq), max(map(abs, dp))))
for f in (10, 30, 50):
    print(f, "box mp-plain", [round(P(new, a, f"multiphase, box {f}%") - P(new, a, f"plain, box {f}%"), 2) for a in assets],
          "paste", [round(P(new, a, f"multiphase, paste {f}%") - P(new, a, f"plain, paste {f}%"), 2) for a in assets],
          "q box", [round(P(new, a, f"multiphase, inlier quantile 0.25, box {f}%") - P(new, a, f"plain, box {f}%"), 2) for a in assets],
          "q-med box", [round(P(new, a, f"multiphase, inlier quantile 0.25, box {f}%") - P(new, a, f"multiphase, box {f}%"), 2) for a in assets])
