"""The quick-size suites re-run with the blur (docs/results/session26/blur/) against the same
suites with session 23's defaults (the files the README's figures come from): per row, train PSNR
before -> after, and the change. usage: python3 compare.py > ../blur/compare.md"""
import glob, json, os

R = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
NEW = os.path.join(R, "session26", "blur")
# (new file, suite, the same suite with session 23's defaults)
PAIRS = [("cmp_default.json", "clean", "session23/cmp_default.json"), ("cmp_default.json", "mattes", "session23/cmp_default.json"),
         ("cmp_spot_suzanne.json", "clean", "session23/cmp_spot.json"), ("cmp_spot_suzanne.json", "mattes", "session23/cmp_spot.json"),
         ("cmp_spot_suzanne.json", "clean", "session23/cmp_suzanne.json"), ("cmp_spot_suzanne.json", "mattes", "session23/cmp_suzanne.json"),
         ("rates_default.json", "rates", "session23/ratesp_default.json"), ("rates_spot.json", "rates", "session23/ratesp_spot.json"),
         ("rates_suzanne.json", "rates", "session23/ratesp_suzanne.json"), ("rates_torus.json", "rates", "session25/new/quick_torus.json"),
         ("rates_vase.json", "rates", "session25/new/quick_vase.json"),
         ("mis_default.json", "misalign", "session22/misp_default.json"), ("mis_spot.json", "misalign", "session22/misp_spot.json"),
         ("mis_suzanne.json", "misalign", "session22/misp_suzanne.json"),
         ("hal_default.json", "hallucinate", "session22/halp_default.json"), ("hal_spot.json", "hallucinate", "session22/halp_spot.json"),
         ("hal_suzanne.json", "hallucinate", "session22/halp_suzanne.json"),
         ("colour_default.json", "colour", "session22/ovp_default.json"), ("colour_suzanne.json", "colour", "session22/ovp_suzanne.json"),
         ("lighting_default.json", "lighting", "session23/lightp_default.json"),
         ("starts.json", "starts", "session22/stp_default.json"), ("starts.json", "starts", "session22/stp_spot.json"),
         ("starts.json", "starts", "session22/stp_suzanne.json")] + [
         (f"{n}_default.json", n, f"session23/{n}_default.json") for n in ("table1", "eps", "grid", "views", "gap", "init", "normal_maps")]


def suites(path):
    try:
        return json.load(open(path))["suites"]
    except (OSError, ValueError):
        return {}


def tail(key):
    return key.split(":", 1)[1].rstrip("/").split("/")[-1]


for new, suite, old in PAIRS:
    o = {k: v for k, v in suites(os.path.join(R, old)).items() if k.startswith(suite + ":")}
    if not o:
        continue
    (okey, ov), = o.items()
    n = {k: v for k, v in suites(os.path.join(NEW, new)).items() if k.startswith(suite + ":") and tail(k) == tail(okey)}
    if not n:
        print(f"\n{suite} {tail(okey)}: not re-run\n")
        continue
    (nkey, nv), = n.items()
    before = {r["method"]: r for r in ov["rows"]}
    print(f"\n### {suite}, {tail(okey)} (`{old}` -> `session26/blur/{new}`)\n")
    print("| row | before | with the blur | change |\n| --- | --- | --- | --- |")
    for r in nv["rows"]:
        b = before.get(r["method"])
        a = r.get("train_psnr_masked")
        if b is None or a is None or b.get("train_psnr_masked") is None:
            continue
        print(f"| {r['method']} | {b['train_psnr_masked']:.2f} | {a:.2f} | {a - b['train_psnr_masked']:+.2f} |")
