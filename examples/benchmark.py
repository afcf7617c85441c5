"""The benchmark as a short script: one synthetic-corruption case, a few presets, timings.

    python examples/benchmark.py --size quick --device cpu
    python examples/benchmark.py --size paper --device cuda:0 --presets multiphase --no-flip
    python examples/benchmark.py --suite init --size quick --device cpu --out init.json

Without --suite: the listed presets on one case. With --suite: exactly `warptex bench --suite`
(any of warptex.bench.SUITES or all, including suites the CLI does not list yet).

Same protocol as `warptex bench` (warptex/bench.py): render the asset with its true textures,
corrupt the targets (elastic deformation + opaque boxes), start from a blurred, colour-shifted
base color, optimize, compare renders with clean renders of the truth.
"""
import argparse
import json
from dataclasses import replace

from warptex.bench import SIZES, SUITES, bench_main, make, markdown_table, run, stage_table
from warptex.device import resolve_device


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="quick", choices=sorted(SIZES))
    ap.add_argument("--device", default=None)
    ap.add_argument("--presets", default="plain,uncertainty,multiphase")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--texture", type=int, default=None, help="override the texture size")
    ap.add_argument("--views", type=int, default=None, help="override the view count")
    ap.add_argument("--resolution", type=int, default=None, help="override the image size")
    ap.add_argument("--no-flip", action="store_true", help="skip FLIP (slow on the CPU at 1024^2)")
    ap.add_argument("--no-profile", action="store_true", help="no per-stage synchronization")
    ap.add_argument("--out", default=None, help="write the rows as JSON here")
    ap.add_argument("--suite", default=None, choices=(*SUITES, "all"),
                    help="run a `warptex bench` suite instead (--presets, --texture, --views, --resolution,"
                         " --no-flip and --no-profile do not apply)")
    ap.add_argument("--quiet", action="store_true", help="no progress bars (with --suite)")
    args = ap.parse_args()
    if args.suite:
        bench_main(argparse.Namespace(assets=[], suite=args.suite, size=args.size, device=args.device,
                                      steps=args.steps, out=args.out or "results.json", quiet=args.quiet))
        return
    device = resolve_device(args.device)
    size = SIZES[args.size]
    for field in ("steps", "texture", "views", "resolution"):
        if getattr(args, field):
            size = replace(size, **{field: getattr(args, field)})
    renderer, case = make(size, device)
    rows = [run(case, name, size, device, with_flip=not args.no_flip, profile=not args.no_profile)
            for name in args.presets.split(",")]
    print(markdown_table(rows))
    print()
    print(stage_table(rows))
    if args.out:
        with open(args.out, "w") as f:
            json.dump([{k: v for k, v in r.items() if k != "config"} for r in rows], f, indent=1, default=str)


if __name__ == "__main__":
    main()
