"""Jobs per minute of `warptex batch`: the same manifest run locally (one job per device at a
time), through Ray, and as one `warptex optimize` process per job (the by-hand baseline), with
the overhead per job and a check that every mode wrote the same maps.

    python examples/batch_throughput.py --size tiny --jobs 8 --device cpu            # 2-core CPU
    python examples/batch_throughput.py --size paper --jobs 8 --modes local,ray      # GPU machine

Sizes: tiny = 2 views of 32 px, 20 steps; quick = 12 views of 128 px, 100 steps; paper = 36 views
of 1024^2, a 2048^2 base color map, 400 steps (the paper's workload), all multiphase. Every job
optimizes the same asset and views with its own seed. `overhead per job` = (wall time x jobs at
once - the sum of the jobs' own times) / jobs: what the runner adds to the jobs' work.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SIZES = {"tiny": dict(views=2, resolution=32, texture=64, steps=20),
         "quick": dict(views=12, resolution=128, texture=128, steps=100),
         "paper": dict(views=36, resolution=1024, texture=2048, steps=400)}


def make_dataset(folder: Path, size: dict, device: str | None) -> tuple[Path, Path]:
    """A GLB of the bundled asset with `texture`^2 maps and its renders from `views` cameras."""
    from warptex.cli import main
    from warptex.export import export_glb
    from warptex.procedural import default_scene

    folder.mkdir(parents=True, exist_ok=True)
    asset = folder / "asset.glb"
    if not asset.exists():
        export_glb(default_scene(texture_size=size["texture"]), asset)
    views = folder / "views"
    if not (views / "transforms.json").exists():
        argv = ["render", str(asset), "--views", str(size["views"]), "--resolution", str(size["resolution"]),
                "--out", str(views)] + (["--device", device.split(",")[0]] if device else [])
        assert main(argv) == 0
    return asset, views / "transforms.json"


def manifest(folder: Path, asset: Path, cameras: Path, jobs: int, steps: int) -> Path:
    path = folder / "jobs.jsonl"
    path.write_text("".join(json.dumps({"name": f"job{i:02d}", "asset": str(asset), "cameras": str(cameras),
                                        "steps": steps, "seed": i}) + "\n" for i in range(jobs)))
    return path


def figures(results, wall: float, slots: int) -> dict:
    done = [r for r in results if r.status == "done"]
    inside = sum(r.seconds for r in done)
    return {"jobs": len(results), "done": len(done), "wall_s": wall, "jobs_per_minute": 60 * len(done) / wall,
            "job_s_mean": inside / max(len(done), 1), "slots": slots,
            "overhead_per_job_s": (wall * slots - inside) / max(len(done), 1),
            "devices": sorted({r.device for r in done}), "gpu_ids": sorted({g for r in done for g in r.gpu_ids})}


def run_processes(path: Path, out: Path, device: str | None) -> dict:
    """One `warptex optimize` process per job, one after another."""
    from warptex.batch import load_manifest
    from warptex.batch.manifest import option_argv

    jobs = load_manifest(path)
    t0 = time.perf_counter()
    for job in jobs:
        argv = [sys.executable, "-m", "warptex", "optimize", job.asset, "--cameras", job.cameras,
                "--out", str(out / job.name), "--quiet", *option_argv(job.options)]
        if device:
            argv += ["--device", device.split(",")[0]]
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return {"jobs": len(jobs), "done": len(jobs), "wall_s": wall, "jobs_per_minute": 60 * len(jobs) / wall,
            "slots": 1}


class GpuUtilization:
    """Mean utilization per GPU while a mode runs, sampled by nvidia-smi every 200 ms (none
    without nvidia-smi)."""

    def __enter__(self):
        import shutil

        self.proc = None
        if shutil.which("nvidia-smi"):
            self.proc = subprocess.Popen(["nvidia-smi", "--query-gpu=index,utilization.gpu", "--format=csv,noheader,nounits",
                                          "-lms", "200"], stdout=subprocess.PIPE, text=True)
        return self

    def __exit__(self, *exc):
        self.mean = {}
        if self.proc is None:
            return
        self.proc.terminate()
        out, _ = self.proc.communicate()
        samples = {}
        for line in out.splitlines():
            try:
                index, value = (int(x) for x in line.split(","))
            except ValueError:
                continue
            samples.setdefault(index, []).append(value)
        self.mean = {i: sum(v) / len(v) for i, v in samples.items()}


def max_map_difference(out_a: Path, out_b: Path) -> float:
    from warptex.imageio import read_image

    worst = 0.0
    for exr in sorted(out_a.glob("*/textures/base_color_0.exr")):
        other = out_b / exr.relative_to(out_a)
        worst = max(worst, float(np.abs(read_image(exr) - read_image(other)).max()))
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="tiny", choices=SIZES)
    parser.add_argument("--jobs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--modes", default="local,ray,processes", help="comma-separated: local, ray, processes")
    parser.add_argument("--device", default=None, help="local devices, e.g. cpu or cpu,cpu or cuda:0 (default all GPUs)")
    parser.add_argument("--ray-cpus", type=int, default=None, help="CPUs of the local Ray instance (default all)")
    parser.add_argument("--gpus-per-job", type=float, default=None)
    parser.add_argument("--work", default="batch-throughput", help="scratch folder")
    parser.add_argument("--out", default="batch_throughput.json")
    args = parser.parse_args()

    import warptex.batch as batch

    size = dict(SIZES[args.size])
    steps = args.steps or size["steps"]
    # Absolute: the manifest names its files, and relative names resolve against its own folder.
    work = Path(args.work).resolve()
    asset, cameras = make_dataset(work / f"data-{args.size}", size, args.device)
    path = manifest(work, asset, cameras, args.jobs, steps)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    report = {"size": args.size, **size, "steps": steps, "jobs": args.jobs, "host_cpus": os.cpu_count(), "modes": {}}
    outs = {}
    for mode in args.modes.split(","):
        out = work / f"{mode}-{stamp}"
        outs[mode] = out
        util = GpuUtilization().__enter__()
        if mode == "local":
            t0 = time.perf_counter()
            results = batch.run(path, out, device=args.device, progress=True)  # a timed-out run still says how far it got
            wall = time.perf_counter() - t0
            report["modes"][mode] = figures(results, wall, len({(r.device, r.host) for r in results}) if args.device is None
                                            else len(args.device.split(",")))
        elif mode == "ray":
            import ray

            t0 = time.perf_counter()
            kwargs = {} if args.ray_cpus is None else {"num_cpus": args.ray_cpus}
            ray.init(address=os.environ.get("RAY_ADDRESS") or "local", include_dashboard=False, log_to_driver=False, **kwargs)
            init_s = time.perf_counter() - t0
            from warptex.batch.ray_runner import default_gpus_per_job, slots

            gpus = args.gpus_per_job if args.gpus_per_job is not None else default_gpus_per_job(ray)
            t0 = time.perf_counter()
            results = batch.run(path, out, ray="auto", gpus_per_job=gpus, progress=True)
            wall = time.perf_counter() - t0
            report["modes"][mode] = {**figures(results, wall, slots(ray, gpus)), "ray_init_s": init_s,
                                     "gpus_per_job": gpus,
                                     "cluster": {k: v for k, v in ray.cluster_resources().items() if k in ("CPU", "GPU")}}
            ray.shutdown()
        elif mode == "processes":
            report["modes"][mode] = run_processes(path, out, args.device)
        else:
            raise SystemExit(f"unknown mode {mode}")
        util.__exit__(None, None, None)
        if util.mean:
            report["modes"][mode]["gpu_utilization_percent"] = util.mean
        print(mode, json.dumps(report["modes"][mode]), flush=True)
    first = next(iter(outs))
    report["max_map_difference_vs_" + first] = {m: max_map_difference(outs[first], o) for m, o in outs.items()}
    Path(args.out).write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
