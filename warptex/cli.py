"""The `warptex` command line: render, optimize, demo, bench, batch.

Every user error (bad file, wrong size, unknown option) ends in one line naming the problem, not a
traceback: WarptexError is caught here.
"""
from __future__ import annotations

import argparse
import os
import sys
import warnings

from .engine import DEFAULT_SUPERSAMPLE
from .errors import WarptexError, printable

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def _positive_int(text: str) -> int:
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _odd_window(text: str) -> int:
    value = _integer(text)
    if value < 0 or (value and value % 2 == 0):
        raise argparse.ArgumentTypeError(f"must be 0 (off) or an odd number of pixels, got {value}")
    return value


def _resolution(text: str) -> int:
    value = _positive_int(text)
    if value < 8:
        raise argparse.ArgumentTypeError(f"must be >= 8, got {value}")
    return value


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _positive_float(text: str) -> float:
    value = _number(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _unit_fraction(text: str) -> float:
    value = _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1 (exclusive), got {text}")
    return value


def _fraction_up_to_1(text: str) -> float:
    """A fraction in (0, 1]: a point of the run (1: the last step), or a rate's final fraction of
    its start (1: constant)."""
    value = _number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be above 0 and at most 1, got {text}")
    return value


def _nonnegative_float(text: str) -> float:
    value = _number(text)
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def _share_or_none(text: str) -> float | str:
    """A share in [0, 1], or "none" (kept as the string, so that it is told from "not given")."""
    if text.strip().lower() == "none":
        return "none"
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, or none, got {text}")
    return value


def _add_environment(p):
    p.add_argument("--env", default=None, metavar="FILE|studio|none",
                   help="image-based lighting: an equirectangular .exr / .hdr, the bundled studio, or none "
                        "(three point lights + ambient) (default studio, in both engines)")
    p.add_argument("--env-intensity", type=_nonnegative_float, default=1.0,
                   help="environment radiance scale (default 1)")


def _texture_size(text: str) -> int:
    from .resample import MAX_TEXTURE_SIZE, MIN_TEXTURE_SIZE

    value = _positive_int(text)
    if not MIN_TEXTURE_SIZE <= value <= MAX_TEXTURE_SIZE:
        raise argparse.ArgumentTypeError(f"must be in {MIN_TEXTURE_SIZE}..{MAX_TEXTURE_SIZE}, got {value}")
    return value


DEVICE_HELP = "Warp device: cpu, cuda:0, ... (default: CUDA if present, else cpu)"
SUPERSAMPLE_HELP = (f"anti-aliasing: k x k shaded samples per pixel (default {DEFAULT_SUPERSAMPLE}, as in every "
                    "warptex command; k = 2 smooths silhouettes and costs about 4x the shading)")


def _add_engine(p) -> None:
    p.add_argument("--engine", default="warp", choices=("warp", "opengl"),
                   help="the engine rendered and optimized through: Warp kernels, or OpenGL (GLSL through "
                        "headless EGL; shaders unlit, lambert, standard) (default warp)")


def _add_render(sub):
    p = sub.add_parser("render", help="render an asset from cameras; writes transforms.json + images")
    p.add_argument("asset", help="GLB / glTF / OBJ file, or 'default' for the bundled procedural asset")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--cameras", help="transforms.json with the cameras to render")
    src.add_argument("--views", type=_positive_int, help="generate this many cameras on a Fibonacci sphere")
    p.add_argument("--resolution", type=_resolution, default=None, help="image size for --views (default 512)")
    p.add_argument("--shader", default="standard", help="unlit, lambert, standard, specular, toon (default standard)")
    p.add_argument("--supersample", type=_positive_int, default=DEFAULT_SUPERSAMPLE, help=SUPERSAMPLE_HELP)
    p.add_argument("--hdr", action="store_true", help="linear HDR frame (default: saturate to [0,1] like an 8-bit framebuffer)")
    p.add_argument("--exr", action="store_true", help="also write linear float EXR images")
    _add_environment(p)
    p.add_argument("--device", default=None, help=DEVICE_HELP)
    p.add_argument("--out", required=True, help="output folder")
    _add_engine(p)
    p.set_defaults(func=_cmd_render)


def _add_optimize(sub):
    from .config import ESTIMATORS, PRESETS
    from .initialization import INIT_METHODS

    p = sub.add_parser("optimize", help="optimize the asset's textures to match target images")
    p.add_argument("asset", help="GLB / glTF / OBJ file, or 'default' for the bundled procedural asset")
    p.add_argument("--cameras", required=True, help="transforms.json whose frames name the target images")
    p.add_argument("--out", required=True, help="output folder (must be empty unless --force)")
    p.add_argument("--preset", default="multiphase", choices=PRESETS, metavar="PRESET",
                   help="which of the paper's methods: plain (Deliot et al. 2024), uncertainty, deformation, "
                        "single_phase, multiphase (default: uncertainty maps + deformation grids, "
                        "warm-up / alignment / refinement), or paper (multiphase with the paper's exact settings)")
    p.add_argument("--steps", type=_positive_int, default=None, help="optimization steps (default 400)")
    p.add_argument("--texture-lr", type=_positive_float, default=None,
                   help="Adam rate of the texture maps at the start, texture units (0..1) per step, decayed (cosine) to "
                        "--lr-decay times it (default 0.1; --preset paper: 1e-3, constant)")
    p.add_argument("--lr-decay", type=_fraction_up_to_1, default=None,
                   help="the texture rate's final fraction of --texture-lr, reached by a cosine over the run; 1 = a "
                        "constant rate (default 0.02, so 2e-3 at the end; --preset paper: 1)")
    p.add_argument("--grid-lr", type=_positive_float, default=None,
                   help="Adam rate of the deformation grids, fractions of the image side per step; used by --preset paper "
                        "only (the default grids take Gauss-Newton steps, which have no rate) (1e-4)")
    p.add_argument("--uncertainty-lr", type=_positive_float, default=None,
                   help="Adam rate of the per-pixel uncertainty s = log sigma^2 per step (default 3e-2; --preset paper: 3e-3)")
    p.add_argument("--inlier-quantile", type=_unit_fraction, default=None, metavar="Q",
                   help="which quantile of a view's errors counts as the inliers' level, for the uncertainty's weights "
                        "and the colour maps (default 0.5, the median). 0.25 holds where half of each view is "
                        "hallucinated (measured: 6.9 dB over plain with 36 views, 1-2 dB with 12) but costs up to "
                        "2.5 dB where a third or less is (docs/results/quality.md)")
    p.add_argument("--inlier-ceiling", type=_nonnegative_float, default=None, metavar="E",
                   help="the most a view's inliers' level may be, as one pixel's squared linear-RGB error summed over "
                        "channels (default 1e-3; 0: none; --preset paper: none): where a third or more of a view is "
                        "hallucinated its median error is an outlier's; scale it with the square of HDR targets' brightness")
    p.add_argument("--gradient-blur", type=_nonnegative_float, default=None, metavar="TEXELS",
                   help="coarse-to-fine texture steps: blur each map's gradient over the seen texels by a Gaussian of "
                        "this many texels at the start, falling to 0 halfway (default 0: off). 4 gained 0.30-2.4 dB "
                        "on corrupted targets with 12 views of 128^2 and a 256^2 map on five assets, 0.18-0.41 dB "
                        "with 24 views of 512^2 (three draws) and -0.02 to +0.36 dB at the paper's 36 x 1024^2, at no "
                        "measurable cost in time. With --preset deformation or single_phase it lets the grids drift on "
                        "clean targets (Suzanne 88 -> 58 dB), and with --init backproject it cost Suzanne 12 dB "
                        "(docs/results/quality.md, sessions 25-26)")
    p.add_argument("--untrusted-fill", type=_nonnegative_float, default=None, metavar="TRUST",
                   help="fill the seen texels whose pixels the uncertainty trusts less than this (mean inlier "
                        "weight) from the trusted texels around them, so that a hallucination the texel followed is "
                        "replaced by its surroundings: at 75%% of the run (those texels then held) and after it; only "
                        "texels whose steps have settled, and only compact patches (default 0.25; 0 = off, as in "
                        "--preset paper). At 12 views of 128^2 it gained 0.1-1.8 dB on corrupted targets on five "
                        "assets, Table 1 and clean targets unchanged; at 24 x 512^2 -0.02 to +0.25 dB, at 36 x "
                        "1024^2 -0.01 to +0.66 (one H200); on the device it adds 0.2 s and about 0.6 GiB to a run at "
                        "36 x 1024^2 (one H100; docs/results/quality.md, sessions 28-33)")
    p.add_argument("--uncertainty-spread", type=_odd_window, default=None, metavar="K",
                   help="spread the uncertainty's distrust in image space: for the first half of the run each "
                        "view's log-variance is raised to its mean over a K x K window of covered pixels, so that a "
                        "hallucinated patch's pixels the texture followed before the uncertainty learned them lose "
                        "their weight with the rest of the patch (default 0: off; odd K). K = 3 gained +0.05 to "
                        "+4.52 dB on corrupted targets with 12 views of 128^2 on five assets (three draws), but cost 0.6-1.0 "
                        "dB where half of each view is hallucinated; not measured at larger sizes "
                        "(docs/results/quality.md, session 31)")
    p.add_argument("--step-agreement", type=_nonnegative_float, default=None, metavar="POWER",
                   help="agreement-scaled texture steps: scale each texel's step by the agreement of the pixels that "
                        "see it to this power at the start, falling to 0 at --step-agreement-until (default 0: off; 2 "
                        "measured). "
                        "With 12 views of 128^2 and a 256^2 map, 2 to halfway gained 0.27-2.9 dB on corrupted targets (Suzanne the most) "
                        "and moved clean ones by -1.7 to +0.6 dB at 89-101 dB (docs/results/quality.md, Rates)")
    p.add_argument("--step-agreement-until", type=_fraction_up_to_1, default=None, metavar="FRACTION",
                   help="the fraction of the steps at which --step-agreement's power has fallen to 0 (default 0.5). "
                        "0.3 (the end of the warm-up phase) with power 2 gained 0.27-0.35 dB on corrupted targets "
                        "over six draws with 12 views of 128^2 and a 256^2 map, and cost 0.09-0.59 dB with 24 views "
                        "of 512^2 and a 1024^2 map (one draw; docs/results/quality.md, Rates)")
    p.add_argument("--colour-init", default=None, choices=("identity", "overlap"),
                   help="where the per-view colour maps start: overlap (the default): each view's per-channel gain to the "
                        "other views' colours where they see the same texels, from the targets alone, so views with an "
                        "exposure or colour cast do not pull the texture before the maps are first fitted; the refits "
                        "are then held near that start for the first quarter of the run, while the texture is still "
                        "far off; or identity (the default until session 23) (docs/results/quality.md, Per-view colour casts)")
    p.add_argument("--colour-clipped-share", type=_share_or_none, default=None, metavar="SHARE|none",
                   help="leave a view's target pixels with a clipped channel (at 0, or at 1 in targets within "
                        "[0, 1]) out of its colour map's refits where they are more than this share of the view's "
                        "pixels (default 0.01: views that a colour cast clipped, not the asset's own black "
                        "texels); 0: in every view; none: never, as before session 40. The vase's hue casts at 24 "
                        "x 512^2 cost 1.42 dB instead of 1.71 and no longer drift over 800 steps; its mixed casts "
                        "lose 0.27 dB (docs/results/quality.md, Session 40)")
    p.add_argument("--colour-skip-clipped", dest="colour_clipped_share", action="store_const", const=0.0,
                   help="the same as --colour-clipped-share 0 (session 39's opt-in)")
    p.add_argument("--reframe", default=None, choices=("shift", "similarity", "off"),
                   help="before the fit, move each view whose target silhouette (alpha) is the rendered one "
                        "shifted (shift), or also zoomed and turned about the principal point where its outline "
                        "tells that from an eroded matte (similarity, the default), into its camera; off "
                        "(--preset paper)")
    p.add_argument("--estimator", default=None, choices=ESTIMATORS,
                   help="finite-difference estimator: sampled (one random sign per channel for the whole map, the "
                        "responses handed to the texels with the sampler's weights; exact for engines that shade "
                        "each pixel from the texture values it samples) or texel (the paper's independent sign per "
                        "texel, for engines that do not) (default sampled; --preset paper: texel)")
    p.add_argument("--maps", default=None,
                   help="comma-separated maps to optimize: base_color, roughness, metallic, emissive "
                        "(default: those of the first three the asset has; normal and occlusion maps stay fixed)")
    p.add_argument("--texture-size", type=_texture_size, default=None, metavar="N",
                   help="optimize (and write) the maps at N texels on their longer side, resampling the asset's "
                        "maps first (default: the asset's own sizes)")
    p.add_argument("--shader", default="standard", help="unlit, lambert, standard, specular, toon (default standard)")
    p.add_argument("--supersample", type=_positive_int, default=DEFAULT_SUPERSAMPLE, help=SUPERSAMPLE_HELP)
    p.add_argument("--hdr", action="store_true", help="linear HDR engine (default: saturate to [0,1], for 8-bit targets)")
    _add_environment(p)
    p.add_argument("--device", default=None, help=DEVICE_HELP)
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default 0)")
    p.add_argument("--init", default="asset", choices=INIT_METHODS,
                   help="starting textures: the asset's maps, a shading-aware back-projection of the targets "
                        "onto the base color, or flat grey (default asset)")
    p.add_argument("--fill-unseen", action="store_true",
                   help="fill texels no view sees smoothly from seen neighbours (default: keep their starting value)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_engine(p)
    p.set_defaults(func=_cmd_optimize)


def _add_demo(sub):
    p = sub.add_parser("demo", help="the default job: corrupted targets of the bundled asset, plain vs multiphase; "
                                    "writes a report")
    p.add_argument("--out", default="warptex-demo", help="output folder, empty or an earlier demo's (default ./warptex-demo)")
    p.add_argument("--device", default=None, help=DEVICE_HELP)
    p.add_argument("--steps", type=_positive_int, default=None, help="steps per run (default 300: a CPU-sized run)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_engine(p)
    p.set_defaults(func=_cmd_demo)


def _add_bench(sub):
    p = sub.add_parser("bench", help="synthetic-corruption benchmark (the paper's Tables 1-3, the rendering gap)")
    p.add_argument("assets", nargs="*", help="assets (default: the bundled procedural asset)")
    p.add_argument("--suite", default="table1", metavar="SUITE",
                   help="table1 (the five presets, paper Table 1), eps / grid / views (sensitivity, Tables 2-3), "
                        "gap (optimized in another engine), init (back-projection start), engines (the Warp and "
                        "OpenGL engines, each as the other's deployment engine), normal_maps (normal map used or "
                        "ignored, studio lighting), all (those eight), "
                        "speed (timed paper workload), scaling (views, image and texture sizes); quality suites "
                        "(defaults, every asset given): clean, rates, misalign, mattes, hallucinate, colour, "
                        "lighting, starts, quality (those eight), several comma-separated (default table1)")
    p.add_argument("--size", default="quick", choices=("quick", "medium", "paper"),
                   help="quick: 12 views of 128^2 (minutes on a CPU); medium (quality suites): 24 views of 512^2, "
                        "a 1024^2 map; paper: the paper's 36 views of 1024^2, a 2048^2 map, 400 steps (for a GPU) "
                        "(default quick)")
    p.add_argument("--device", default=None, help=DEVICE_HELP)
    p.add_argument("--steps", type=_positive_int, default=None, help="override the size's step count")
    p.add_argument("--views", type=_positive_int, default=None,
                   help="override the size's number of training views (for the quality suites: how many views see "
                        "each texel decides how much a robust fit can outvote)")
    p.add_argument("--draws", type=_positive_int, default=1,
                   help="--suite rates|colour: draw the standard corruption this many times (seeds 0, 1, ...) and "
                        "report its rows as the mean over the draws (one draw decides little: on Suzanne the "
                        "defaults end 12 dB apart between draws) (default 1)")
    p.add_argument("--colour-init", default=None, choices=("identity", "overlap"),
                   help="quality suites: where the per-view colour maps start in every fit (optimize's "
                        "--colour-init) (default: the optimizer's, overlap)")
    p.add_argument("--out", default="results.json", help="results file (JSON; the tables are printed) (default results.json)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_engine(p)
    p.set_defaults(func=_cmd_bench)


def _add_batch(sub):
    p = sub.add_parser("batch", help="many assets: a manifest of optimize jobs, on this machine or a Ray cluster")
    p.add_argument("manifest", help="JSON lines or CSV, one job per line (asset, cameras, optimize options), "
                                    "or a folder of <name>/{asset.glb, views/transforms.json}")
    p.add_argument("--out", required=True, help="batch folder: <name>/ per job, summary.csv/.json, index.html")
    p.add_argument("--ray", default=None, metavar="auto|ADDRESS",
                   help="run each job as a Ray task: 'auto' (this machine's cluster, else a local Ray) "
                        "or a cluster address (needs pip install \"warptex[ray]\")")
    p.add_argument("--gpus-per-job", type=float, default=None, metavar="F",
                   help="GPUs per Ray task (default 1 on a cluster with GPUs, else 0; 0.5 packs two per GPU)")
    p.add_argument("--max-retries", type=int, default=1, metavar="N",
                   help="runs again a job that failed unexpectedly (not by its inputs) up to N times (default 1)")
    p.add_argument("--resume", action="store_true", help="skip the jobs complete in --out, redo the others")
    p.add_argument("--device", default=None,
                   help="Warp device(s), comma-separated: one job per listed device at a time "
                        "(default: every CUDA device, else cpu)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_batch)


def _cmd_render(args) -> int:
    from .jobs import render_job

    return render_job(args)


def _cmd_optimize(args) -> int:
    from .jobs import optimize_job

    return optimize_job(args)


def _cmd_demo(args) -> int:
    from .demo import run_demo
    from .jobs import resolve_device_arg

    # run_demo stages and commits OUT like optimize's: a rerun replaces the previous demo, never a user's file
    run_demo(out=args.out, device=resolve_device_arg(args.device), steps=args.steps, progress=not args.quiet,
             engine=args.engine)
    return 0


def _cmd_bench(args) -> int:
    from .bench import bench_main
    from .jobs import resolve_device_arg

    _check_results_file(args.out)  # before a run of minutes, not after it
    args.device = resolve_device_arg(args.device)
    bench_main(args)
    return 0


def _check_results_file(out: str) -> None:
    """`bench --out`: a file path whose folder exists and is writable, not a folder."""
    from pathlib import Path

    if not str(out).strip():
        raise WarptexError("empty path; give the results file's path", "--out ''")
    path = Path(out)
    if path.is_dir():
        raise WarptexError("is a folder; --out names the results JSON file", out)
    folder = path.absolute().parent
    if not folder.is_dir():
        raise WarptexError(f"folder {folder} does not exist", out)
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise WarptexError("cannot be written (permissions)", out)


def _cmd_batch(args) -> int:
    """0 when every job is done, 1 when some failed (each one's error is in the summary)."""
    from .batch import run

    results = run(args.manifest, args.out, ray=args.ray, gpus_per_job=args.gpus_per_job,
                  max_retries=args.max_retries, resume=args.resume, device=args.device, progress=not args.quiet)
    failed = [r for r in results if r.status == "failed"]
    for r in failed:
        print(f"warptex: job {r.name} failed: {r.error}", file=sys.stderr)
    done = sum(r.status in ("done", "skipped") for r in results)
    print(f"batch: {done} of {len(results)} jobs done; summary in {args.out}/summary.csv, {args.out}/index.html")
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="warptex",
        description="Optimize the textures of a 3D asset so that its renders match target images "
                    "(AI-generated, misaligned, hallucinating), through a black-box engine on NVIDIA Warp.",
        epilog="`warptex COMMAND --help` lists a command's options. Start with `warptex demo`.")
    parser.add_argument("--version", action="version", version=f"warptex {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_render, _add_optimize, _add_demo, _add_bench, _add_batch):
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
            print(f"warptex: warning: {printable(message)}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 user error, 130 interrupted)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or argparse's usage error (already printed)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    args.argv = argv  # the report says which command made it
    _quiet_warp()
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warnings(warnings.showwarning)
        try:
            code = args.func(args)
        except WarptexError as exc:
            print(f"warptex: error: {printable(exc)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("warptex: interrupted", file=sys.stderr)
            return 130
        except MemoryError:  # past the documented limits, the machine's memory is the last one
            print("warptex: error: out of memory: use fewer views, smaller images or smaller textures",
                  file=sys.stderr)
            return 2
        except OSError as exc:  # disk full, permissions: the environment, not a bug
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"warptex: error: {printable(where)}{printable(exc.strerror or exc)}", file=sys.stderr)
            return 2
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
