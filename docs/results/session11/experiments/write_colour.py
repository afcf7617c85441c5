import json
R = "/work/main/docs/results/"
def rows(fs):
    out = {}
    for f in fs:
        try:
            s = json.load(open(R + f))["suites"]
        except FileNotFoundError:
            continue
        for k, v in s.items():
            for r in v["rows"]:
                out[(k.split(":")[-1].split("/")[-1], r["method"])] = r
    return out
new = rows(["session11/colour_bs.json", "session11/colour_suzanne.json"])
old = rows(["session8/colour_default.json", "session8/colour_spot_suzanne.json"])
assets = ["default", "spot.obj", "Suzanne.gltf"]
P = lambda d, a, m: d[(a, m)]["train_psnr_masked"]
kinds = ("hue", "exposure", "white_balance", "mixed")
lab = {"hue": "hue", "exposure": "exposure", "white_balance": "white balance", "mixed": "mixed"}
L = ["| a third of the views shifted | bundled | tint | Spot | tint | Suzanne | tint |", "| --- | --- | --- | --- | --- | --- | --- |",
     "| nothing (unshifted) | " + " | ".join(f"{P(new, a, 'multiphase, unshifted'):.2f} | –" for a in assets) + " |"]
for k in kinds:
    L.append(f"| {lab[k]} | " + " | ".join(f"{P(new, a, f'multiphase, {k}'):.2f} / {P(new, a, f'multiphase, no colour maps, {k}'):.2f} / {P(new, a, f'paper settings, {k}'):.2f} | {new[(a, f'multiphase, {k}')]['tint']:.3f}" for a in assets) + " |")
print("\n".join(L)); print()
L = ["| standard corruption, a third of the views shifted | bundled | Spot | Suzanne |", "| --- | --- | --- | --- |"]
for k, m in [("nothing (unshifted)", "multiphase, standard corruption")] + [(lab[k], f"multiphase, standard corruption + {k}") for k in kinds]:
    L.append(f"| {k} | " + " | ".join(f"{P(new, a, m):.2f} / {new[(a, m)]['heldout_psnr_masked']:.2f}, {new[(a, m)]['tint']:.3f}" for a in assets) + " |")
print("\n".join(L)); print()
for a in assets:
    base, bh = P(new, a, "multiphase, standard corruption"), new[(a, "multiphase, standard corruption")]["heldout_psnr_masked"]
    print(a, "cost train", [round(base - P(new, a, f"multiphase, standard corruption + {k}"), 2) for k in kinds],
          "held", [round(bh - new[(a, f"multiphase, standard corruption + {k}")]["heldout_psnr_masked"], 2) for k in kinds])
    print(a, "vs s8 clean casts", [(round(P(old, a, f"multiphase, {k}"), 2), round(P(new, a, f"multiphase, {k}"), 2)) for k in kinds if (a, f"multiphase, {k}") in old])
    print(a, "vs s8 std casts", [(round(P(old, a, f"multiphase, standard corruption + {k}"), 2), round(P(new, a, f"multiphase, standard corruption + {k}"), 2)) for k in kinds if (a, f"multiphase, standard corruption + {k}") in old])
    print(a, "maps recover", [round(P(new, a, f"multiphase, {k}") - P(new, a, f"multiphase, no colour maps, {k}"), 2) for k in kinds], "tints", max(new[(a, f'multiphase, {k}')]['tint'] for k in kinds), max(new[(a, f'multiphase, standard corruption + {k}')]['tint'] for k in kinds))
