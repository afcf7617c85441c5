"""Issue 10 point 1 across sizes: for each texture-rate setting of the rates suite, how far below
the best setting of its (asset, size, blur) sweep it ends (mean train PSNR of the standard
corruption, multiphase), from the results files of sessions 23-26. usage: python3 regret.py"""
import glob, json, os
from collections import defaultdict

R = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def label(method):
    """'multiphase lr 0.005 decay 0.05' / 'multiphase 5e-3/0.05' / 'multiphase (defaults)' -> a key."""
    m = method.replace("multiphase", "").strip()
    if "default" in m:
        return "defaults"
    if m.startswith("lr"):
        _, lr, _, decay = m.split()
    else:
        lr, decay = m.split("/")
    return f"{float(lr):g}/{float(decay):g}"


def suite_rows(path):
    d = json.load(open(path))
    (s,) = [v for k, v in d["suites"].items() if k.startswith("rates:")]
    return {label(r["method"]): r["train_psnr_masked"] for r in s["rows"] if r["method"].startswith("multiphase")}


def jsonl_rows(path, asset=None):
    by = defaultdict(list)
    for line in open(path):
        r = json.loads(line)
        if asset is None or asset in r["asset"]:
            by[label(r["method"])].append(r["train_psnr_masked"])
    return {k: sum(v) / len(v) for k, v in by.items()}


sweeps = {}  # (size, blur, asset) -> {setting: PSNR}
for a, f in (("bundled", "session23/ratesp_default.json"), ("spot", "session23/ratesp_spot.json"),
             ("suzanne", "session23/ratesp_suzanne.json"), ("torus", "session25/new/quick_torus.json"),
             ("vase", "session25/new/quick_vase.json")):
    sweeps["quick", "off", a] = suite_rows(os.path.join(R, f))
for a in ("default", "spot", "suzanne", "torus", "vase"):
    f = os.path.join(R, f"session26/blur/rates_{a}.json")
    if os.path.exists(f):
        try:
            sweeps["quick", "4", a.replace("default", "bundled")] = suite_rows(f)
        except ValueError:
            pass
for a, f in (("bundled", "session25/gpu/s25a/ratesm_default.json"), ("spot", "session25/gpu/s25a/ratesm_spot.json"),
             ("suzanne", "session25/gpu/s25b/ratesm_suzanne.json")):
    sweeps["medium", "off", a] = suite_rows(os.path.join(R, f))
for a in ("default", "spot", "suzanne", "torus", "vase"):
    f = glob.glob(os.path.join(R, f"session26/gpu/s26?/ratesmb_{a}.json"))[0]
    sweeps["medium", "4", a.replace("default", "bundled")] = suite_rows(f)
sweeps["paper", "off", "bundled"] = jsonl_rows(os.path.join(R, "session25/gpu/s25e/rd.jsonl"))
sweeps["paper", "off", "spot"] = jsonl_rows(os.path.join(R, "session25/gpu/s25d/rs.jsonl"))
sweeps["paper", "off", "suzanne"] = jsonl_rows(os.path.join(R, "session23/gpu/s23c/rz.jsonl"))
sweeps["paper", "4", "suzanne"] = jsonl_rows(os.path.join(R, "session26/gpu/s26c/rpb.jsonl"))

settings = sorted({k for v in sweeps.values() for k in v}, key=lambda k: (k != "defaults", k))
print("gap below the best setting of each sweep, dB (blank: not run)\n")
print("| size | blur | asset | best | " + " | ".join(settings) + " |")
print("|" + "---|" * (4 + len(settings)))
worst = defaultdict(float)
for key in sorted(sweeps):
    rows = sweeps[key]
    best = max(rows.values())
    cells = []
    for s in settings:
        if s in rows:
            gap = best - rows[s]
            cells.append(f"{gap:.2f}")
            worst[key[1], s] = max(worst[key[1], s], gap)
        else:
            cells.append("")
    print(f"| {key[0]} | {key[1]} | {key[2]} | {best:.2f} | " + " | ".join(cells) + " |")
for blur in ("off", "4"):
    print(f"\nblur {blur}: largest gap of each setting over the sweeps it was run in: " +
          ", ".join(f"{s} {worst[blur, s]:.2f}" for s in settings if (blur, s) in worst))
