"""Print README tables from res/*.json (session 15). usage: gen.py RESDIR TABLE"""
import json, sys, os
R = sys.argv[1]; T = sys.argv[2]
OLD = "/work/main/docs/results/session14"
AS = ["default", "spot", "suzanne"]
def rows(suite, a, d=R):
    f = f"{d}/{suite}_{a}.json"
    if not os.path.exists(f): return None
    return {r["method"]: r for r in list(json.load(open(f))["suites"].values())[0]["rows"]}
def f2(x): return "–" if x is None else ("inf" if x == float("inf") else f"{x:.2f}")
def th(r): return f"{f2(r['train_psnr_masked'])} / {f2(r['heldout_psnr_masked'])}"
def rec(r): return "–" if r.get("grid_recovery") is None else f"{100*r['grid_recovery']:.0f}%"
if T == "clean":
    rs = [rows("clean", a) for a in AS]
    names = [("start (flat 0.5)", "start (flat 0.5)"), ("plain", "plain"), ("uncertainty", "uncertainty"), ("deformation", "deformation"),
             ("single_phase", "single_phase"), ("multiphase", "multiphase (default)"), ("paper", "paper (`--preset paper`)"),
             ("exact gradient (plain loss, same rates)", "exact gradient, plain loss")]
    print("| method | bundled | Spot | Suzanne |\n| --- | --- | --- | --- |")
    for k, lab in names: print(f"| {lab} | " + " | ".join(th(r[k]) for r in rs) + " |")
    g = lambda r: " / ".join(f"{(r[m].get('grid_rms_px') or 0):.3f}" for m in ("deformation", "single_phase", "multiphase")) + " px"
    print("| grid RMS on these aligned targets (deformation / single / multi) | " + " | ".join(g(r) for r in rs) + " |")
elif T == "misalign":
    rs = [rows("misalign", a) for a in AS]
    print("| misalignment | bundled | recovered | Spot | recovered | Suzanne | recovered |\n| --- | --- | --- | --- | --- | --- | --- |")
    print("| none (clean targets) | " + " | ".join(f"– / {f2(r['multiphase, clean targets']['train_psnr_masked'])} | –" for r in rs) + " |")
    for kind, lab in (("elastic", "elastic"), ("rigid", "shifted"), ("zoom", "zoomed"), ("roll", "turned")):
        for px in (2, 4, 8):
            cells = []
            for r in rs:
                u, m = r[f"uncertainty, {kind} {px} px"], r[f"multiphase, {kind} {px} px"]
                cells.append(f"{f2(u['train_psnr_masked'])} / {f2(m['train_psnr_masked'])} | {rec(m)}")
            print(f"| {lab} {px} px | " + " | ".join(cells) + " |")
elif T == "mattes":
    rs = [rows("mattes", a) for a in AS]; os_ = [rows("mattes", a, OLD) for a in AS]
    print("| matte (colours premultiplied) | bundled: plain / session 14 / now | Spot: plain / session 14 / now | Suzanne: plain / session 14 / now |\n| --- | --- | --- | --- |")
    for kind, lab in (("erode", "eroded"), ("dilate", "dilated")):
        for px in (1, 2):
            cells = [f"{f2(r[f'plain, {kind} {px} px']['train_psnr_masked'])} / {f2(o[f'multiphase, {kind} {px} px']['train_psnr_masked'])} / {f2(r[f'multiphase, {kind} {px} px']['train_psnr_masked'])}" for r, o in zip(rs, os_)]
            print(f"| {lab} {px} px | " + " | ".join(cells) + " |")
elif T == "hallucinate":
    rs = [rows("hallucinate", a) for a in AS]
    print("| hallucinated | bundled: plain / uncertainty / multiphase / quartile | Spot: plain / uncertainty / multiphase / quartile | Suzanne: plain / uncertainty / multiphase / quartile |\n| --- | --- | --- | --- |")
    print("| none (clean, multiphase) | " + " | ".join(f2(r["multiphase, clean targets"]["train_psnr_masked"]) for r in rs) + " |")
    for mode in ("box", "paste"):
        for f in (10, 30, 50):
            cells = [" / ".join(f2(r[f"{m}, {mode} {f}%"]["train_psnr_masked"]) for m in ("plain", "uncertainty", "multiphase", "multiphase, inlier quantile 0.25")) for r in rs]
            print(f"| {mode} {f}% | " + " | ".join(cells) + " |")
elif T == "colour":
    rs = [rows("colour", a) for a in AS]
    print("| a third of the views shifted | bundled | tint | Spot | tint | Suzanne | tint |\n| --- | --- | --- | --- | --- | --- | --- |")
    print("| nothing (unshifted) | " + " | ".join(f"{f2(r['multiphase, unshifted']['train_psnr_masked'])} | –" for r in rs) + " |")
    for k, lab in (("hue", "hue"), ("exposure", "exposure"), ("white_balance", "white balance"), ("mixed", "mixed")):
        cells = [" / ".join(f2(r[f"{m}, {k}"]["train_psnr_masked"]) for m in ("multiphase", "multiphase, no colour maps", "paper settings")) + f" | {r[f'multiphase, {k}']['tint']:.3f}" for r in rs]
        print(f"| {lab} | " + " | ".join(cells) + " |")
    print()
    print("| standard corruption, a third of the views shifted | bundled | Spot | Suzanne |\n| --- | --- | --- | --- |")
    for k, lab in (("", "nothing (unshifted)"), (" + hue", "hue"), (" + exposure", "exposure"), (" + white_balance", "white balance"), (" + mixed", "mixed")):
        cells = [f"{th(r['multiphase, standard corruption' + k])}, {r['multiphase, standard corruption' + k]['tint']:.3f}" for r in rs]
        print(f"| {lab} | " + " | ".join(cells) + " |")
elif T == "starts":
    rs = [rows("starts", a) for a in AS]
    print("| start | bundled | Spot | Suzanne |\n| --- | --- | --- | --- |")
    for k, lab in (("asset", "`--init asset` (the true texture)"), ("flat", "`--init flat` (0.5)"), ("backproject", "`--init backproject`")):
        print(f"| {lab} | " + " | ".join(f"{f2(r[f'start: {k}']['train_psnr_masked'])} -> {f2(r[f'multiphase from {k}']['train_psnr_masked'])}" for r in rs) + " |")
    for px in (2, 4):
        print(f"| `--init asset`, views rendered {px} px off only (recovery) | " + " | ".join(f"inf -> {f2(r[f'multiphase from asset, rigid {px} px only']['train_psnr_masked'])} ({rec(r[f'multiphase from asset, rigid {px} px only'])})" for r in rs) + " |")
elif T == "rates":
    for a in AS:
        r = list(json.load(open(f"{R}/rates_{a}.json"))["suites"].values())[0]["rows"]
        for x in r: print(a, x["method"], th(x), x.get("draw_train_psnr"))
elif T == "delta":
    import glob
    for f in sorted(glob.glob(f"{R}/*.json")):
        b = os.path.basename(f)[:-5]; s, a = b.split("_", 1)
        new, old = rows(s, a), rows(s, a, OLD)
        if not new or not old: continue
        for k, r in new.items():
            if k in old:
                d = r["train_psnr_masked"] - old[k]["train_psnr_masked"]
                if abs(d) > 0.005 and d == d: print(f"{b:22s} {k:55s} {f2(old[k]['train_psnr_masked'])} -> {f2(r['train_psnr_masked'])} ({d:+.2f})")
