import ast
rows = {}
for l in open("/work/scratch/s11/r_medium.log"):
    parts = l.split(" ", 5)
    asset = parts[0].split("/")[-1]; method = parts[2]; case = parts[3]
    d = ast.literal_eval(parts[5][parts[5].index("{'train"):parts[5].rindex("}") + 1])
    rows[(asset, case, method)] = (d, parts[5].rsplit(" ", 1)[-1].strip())
L = ["| medium size (24 x 512^2), CPU | uncertainty | multiphase | recovered | multiphase - uncertainty |", "| --- | --- | --- | --- | --- |"]
for asset, name in (("default", "bundled"), ("spot.obj", "Spot")):
    for case in ("elastic4", "elastic8"):
        u = rows.get((asset, case, "uncertainty")); m = rows.get((asset, case, "multiphase"))
        if not (u and m):
            continue
        L.append(f"| {name}, elastic {case[7:]} px | {u[0]['train_psnr_masked']:.2f} / {u[0]['heldout_psnr_masked']:.2f} | {m[0]['train_psnr_masked']:.2f} / {m[0]['heldout_psnr_masked']:.2f} | {100 * m[0]['grid_recovery']:.0f}% | {m[0]['train_psnr_masked'] - u[0]['train_psnr_masked']:+.2f} |")
print("\n".join(L))
for k, v in rows.items():
    print(k, v[1])
