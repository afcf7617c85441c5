"""Compare two `warptex bench` result files metric by metric (e.g. CUDA against the CPU backend).

    python examples/compare_results.py cuda.json cpu.json [--labels CUDA CPU]

Prints, per suite and method, every PSNR of both files and their difference, then the largest
absolute difference (issue 6 asks for table1 on `quick` within 0.1 dB between the backends).
"""
import argparse
import json


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--labels", nargs=2, default=("A", "B"))
    args = ap.parse_args()
    a, b = (json.load(open(p)) for p in (args.a, args.b))
    la, lb = args.labels
    print(f"{la}: {a.get('device')}   {lb}: {b.get('device')}")
    worst = 0.0
    for suite, sa in a["suites"].items():
        sb = b["suites"].get(suite)
        if sb is None:
            continue
        rows_b = {r["method"]: r for r in sb["rows"]}
        for ra in sa["rows"]:
            rb = rows_b.get(ra["method"])
            if rb is None:
                continue
            for key in sorted(k for k in ra if "psnr" in k):
                if ra[key] is None or rb.get(key) is None:
                    continue
                diff = abs(ra[key] - rb[key])
                worst = max(worst, diff)
                print(f"- {ra['method']} {key}: {la} {ra[key]:.3f}  {lb} {rb[key]:.3f}  diff {diff:.3f}")
    print(f"largest PSNR difference {worst:.3f} dB")


if __name__ == "__main__":
    main()
