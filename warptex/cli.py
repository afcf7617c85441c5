"""The `warptex` command line: render, optimize, demo, bench.

Every user error (bad file, wrong size, unknown option) ends in one line naming the problem, not a
traceback: WarptexError is caught here.
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings

from .errors import WarptexError

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _resolution(text: str) -> int:
    value = _positive_int(text)
    if value < 8:
        raise argparse.ArgumentTypeError(f"must be >= 8, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _nonnegative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def _add_environment(p):
    p.add_argument("--env", default="studio", metavar="FILE|studio|none",
                   help="image-based lighting: an equirectangular .exr / .hdr, the bundled studio (default), "
                        "or none (three point lights + ambient)")
    p.add_argument("--env-intensity", type=_nonnegative_float, default=1.0,
                   help="environment radiance scale (default 1)")


def _add_render(sub):
    p = sub.add_parser("render", help="render an asset from cameras; writes transforms.json + images")
    p.add_argument("asset", help="GLB / glTF / OBJ file, or 'default' for the bundled procedural asset")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--cameras", help="transforms.json with the cameras to render")
    src.add_argument("--views", type=_positive_int, help="generate this many cameras on a Fibonacci sphere")
    p.add_argument("--resolution", type=_resolution, default=None, help="image size for --views (default 512)")
    p.add_argument("--shader", default="standard", help="unlit, lambert, standard, specular, toon")
    p.add_argument("--supersample", type=_positive_int, default=2, help="anti-aliasing factor (default 2)")
    p.add_argument("--hdr", action="store_true", help="linear HDR frame (default: saturate to [0,1] like an 8-bit framebuffer)")
    p.add_argument("--exr", action="store_true", help="also write linear float EXR images")
    _add_environment(p)
    p.add_argument("--device", default=None, help="Warp device: cpu, cuda:0 (default: CUDA if present)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_cmd_render)


def _add_optimize(sub):
    from .config import PRESETS
    from .initialization import INIT_METHODS

    p = sub.add_parser("optimize", help="optimize the asset's textures to match target images")
    p.add_argument("asset", help="GLB / glTF / OBJ file, or 'default' for the bundled procedural asset")
    p.add_argument("--cameras", required=True, help="transforms.json whose frames name the target images")
    p.add_argument("--out", required=True, help="output folder (must be empty unless --force)")
    p.add_argument("--preset", default="multiphase", choices=PRESETS)
    p.add_argument("--steps", type=_positive_int, default=None, help="optimization steps (default 400)")
    p.add_argument("--texture-lr", type=_positive_float, default=None, help="texture learning rate (default 1e-3)")
    p.add_argument("--grid-lr", type=_positive_float, default=None, help="grid learning rate, image fractions (1e-4)")
    p.add_argument("--uncertainty-lr", type=_positive_float, default=None,
                   help="log-variance learning rate (3e-3)")
    p.add_argument("--maps", default=None,
                   help="comma-separated maps to optimize: base_color, roughness, metallic, emissive "
                        "(default: the first three; normal and occlusion maps stay fixed)")
    p.add_argument("--shader", default="standard", help="unlit, lambert, standard, specular, toon")
    p.add_argument("--supersample", type=_positive_int, default=1, help="anti-aliasing factor (default 1)")
    p.add_argument("--hdr", action="store_true", help="linear HDR engine (default: saturate to [0,1], for 8-bit targets)")
    _add_environment(p)
    p.add_argument("--device", default=None, help="Warp device: cpu, cuda:0 (default: CUDA if present)")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default 0)")
    p.add_argument("--init", default="asset", choices=INIT_METHODS,
                   help="starting textures: the asset's maps, a shading-aware back-projection of the targets "
                        "onto the base color, or flat grey (default asset)")
    p.add_argument("--fill-unseen", action="store_true",
                   help="fill texels no view sees smoothly from seen neighbours (default: keep their starting value)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_optimize)


def _add_demo(sub):
    p = sub.add_parser("demo", help="the default job: corrupted targets of the bundled asset, plain vs multiphase")
    p.add_argument("--out", default="warptex-demo", help="output folder (default ./warptex-demo)")
    p.add_argument("--device", default=None)
    p.add_argument("--steps", type=_positive_int, default=None, help="steps per run (default: a CPU-sized run)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_demo)


def _add_bench(sub):
    p = sub.add_parser("bench", help="synthetic-corruption benchmark (the paper's Tables 1-3, the rendering gap)")
    p.add_argument("assets", nargs="*", help="assets (default: the bundled procedural asset)")
    p.add_argument("--suite", default="table1",
                   choices=("table1", "eps", "grid", "views", "gap", "init", "normal_maps", "all", "speed", "scaling"))
    p.add_argument("--size", default="quick", choices=("quick", "paper"))
    p.add_argument("--device", default=None)
    p.add_argument("--steps", type=_positive_int, default=None, help="override the size's step count")
    p.add_argument("--out", default="results.json")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_bench)


def _cmd_render(args) -> int:
    from .jobs import render_job

    return render_job(args)


def _cmd_optimize(args) -> int:
    from .jobs import optimize_job

    return optimize_job(args)


def _cmd_demo(args) -> int:
    from .demo import run_demo
    from .jobs import resolve_device_arg

    run_demo(out=args.out, device=resolve_device_arg(args.device), steps=args.steps, progress=not args.quiet)
    return 0


def _cmd_bench(args) -> int:
    from .bench import bench_main
    from .jobs import resolve_device_arg

    args.device = resolve_device_arg(args.device)
    bench_main(args)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="warptex", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_render, _add_optimize, _add_demo, _add_bench):
        add(sub)
    return parser


def _quiet_warp() -> None:
    """Keep Warp's init banner and per-module load lines off stdout: the Warp installed here (1.19)
    has `config.log_level` and ignores the `config.quiet` that warptex/__init__.py sets."""
    import warp as wp

    level = getattr(wp, "LOG_WARNING", None)
    if level is not None and hasattr(wp.config, "log_level"):
        wp.config.log_level = max(wp.config.log_level, level)


def _one_line_warnings(show):
    """showwarning that prints warptex's own warnings as `warptex: warning: <file>: <problem>`."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if os.path.abspath(filename).startswith(_PACKAGE_DIR + os.sep):
            print(f"warptex: warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 user error, 130 interrupted)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or argparse's usage error (already printed)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    _quiet_warp()
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warnings(warnings.showwarning)
        try:
            code = args.func(args)
        except WarptexError as exc:
            print(f"warptex: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("warptex: interrupted", file=sys.stderr)
            return 130
        except OSError as exc:  # disk full, permissions: the environment, not a bug
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"warptex: error: {where}{exc.strerror or exc}", file=sys.stderr)
            return 2
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
