import json
R = "/work/main/docs/results/session11/"
s = json.load(open(R + "mattes.json"))["suites"]
new = {(k.split(":")[-1].split("/")[-1], r["method"]): r for k, v in s.items() for r in v["rows"]}
old = {}
for l in open(R + "experiments/mattes_s10.log"):
    d = json.loads(l); a = d["asset"].split("/")[-1]; old[(a, d["case"])] = d
assets = ["default", "spot.obj", "Suzanne.gltf"]
lines = ["| matte (colours premultiplied) | bundled: plain / session 10 / now | Spot: plain / session 10 / now | Suzanne: plain / session 10 / now |",
         "| --- | --- | --- | --- |"]
for kind in ("erode", "dilate"):
    for px in (1, 2):
        c = f"{kind} {px} px"
        lines.append(f"| {'eroded' if kind == 'erode' else 'dilated'} {px} px | " + " | ".join(
            f"{new[(a, f'plain, {c}')]['train_psnr_masked']:.2f} / {old[(a, c)]['train']:.2f} / {new[(a, f'multiphase, {c}')]['train_psnr_masked']:.2f}" for a in assets) + " |")
print("\n".join(lines))
print("erosions", {a: [round(new[(a, f'multiphase, {k} {p} px')]['matte_erosion'], 2) for k in ('erode', 'dilate') for p in (1, 2)] for a in assets})
print("grid rms", {a: [round(new[(a, f'multiphase, {k} {p} px')]['grid_rms_px'], 3) for k in ('erode', 'dilate') for p in (1, 2)] for a in assets})
print("s10 grid rms", {a: [round(old[(a, f'{k} {p} px')]['grid_rms_px'], 3) for k in ('erode', 'dilate') for p in (1, 2)] for a in assets})
print("heldout", {a: [round(new[(a, f'multiphase, {k} {p} px')]['heldout_psnr_masked'], 2) for k in ('erode', 'dilate') for p in (1, 2)] for a in assets})
