"""`warptex.batch.run`: a manifest of jobs into one output folder, on this machine or through
Ray, with per-job isolation, --resume, progress and the summary."""
from __future__ import annotations

import os
import time
from pathlib import Path

from ..errors import WarptexError
from .job import JobResult, completed, remove_partials, run_job
from .manifest import Job, jobs_from_dicts, load_manifest
from .progress import BatchProgress
from .summary import remove_stale_temporaries, write_summary

LOCK = ".warptex-batch.lock"


def run(jobs, out, *, ray: str | None = None, gpus_per_job: float | None = None, max_retries: int = 1,
        resume: bool = False, device: str | list | None = None, progress: bool = True,
        stream=None) -> list[JobResult]:
    """Run a batch of optimize jobs into `out/<job name>/`; returns one JobResult per job, in order.

    jobs: a manifest path (JSON lines, CSV, or a folder of jobs: `load_manifest`), or a list of
        Job or of dicts written like manifest lines (paths relative to the working directory).
    out: the batch folder; it must be empty or new unless `resume`.
    ray: None runs on this machine (one job per device at a time); 'auto' or a cluster address
        runs each job as a Ray task.
    gpus_per_job: GPUs each Ray task asks for (default: 1 on a cluster with GPUs, else 0).
    max_retries: how often a job that failed unexpectedly (not by its inputs) is run again.
    resume: skip the jobs complete in `out` with the same asset, cameras and options; redo the rest.
    device: Warp device(s) of the jobs, e.g. 'cpu', 'cuda:1' or 'cuda:0,cuda:1' (locally one job
        per listed device at a time; default every CUDA device, else the CPU). Under Ray the
        default is the task's GPU, else the CPU.
    progress: one line per finished job on `stream` (default stderr).

    Bad inputs fail their job only (its one-line error is in the result and the summary). A job
    is complete once its folder holds `job.json`, written last. `out/summary.csv`,
    `out/summary.json` and `out/index.html` are rewritten after every job.
    """
    if isinstance(jobs, (str, os.PathLike)):
        jobs = load_manifest(jobs)
    else:
        jobs = list(jobs)
        if jobs and not isinstance(jobs[0], Job):
            jobs = jobs_from_dicts(jobs)
    if not jobs:
        raise WarptexError("no job to run")
    if max_retries < 0:
        raise WarptexError(f"--max-retries must be >= 0, got {max_retries}")
    if gpus_per_job is not None and not gpus_per_job >= 0:
        raise WarptexError(f"--gpus-per-job must be >= 0, got {gpus_per_job}")
    if gpus_per_job is not None and ray is None:
        raise WarptexError("--gpus-per-job applies to --ray only (locally each job has one device)")
    devices = _devices(device)
    # The runner first: a batch that cannot start (no Ray, too few GPUs) writes nothing at all.
    ray_module, started_ray = None, False
    if ray is not None:
        from . import ray_runner

        ray_module, started_ray = ray_runner.connect(ray)
    try:
        if ray_module is not None:
            if gpus_per_job is None:
                gpus_per_job = ray_runner.default_gpus_per_job(ray_module)
            ray_runner.check_gpus(ray_module, gpus_per_job)
            slots = ray_runner.slots(ray_module, gpus_per_job)
            runner = f"ray ({ray}, {gpus_per_job:g} GPU per job, {slots} at once)"
        else:
            from .local import default_devices

            devices = devices or default_devices()
            slots = len(devices)
            runner = f"local ({', '.join(devices)})"
        out = _prepare_out(out, resume)
        lock = _lock(out)
        try:
            return _run(jobs, out, resume, runner, slots, ray_module, gpus_per_job, max_retries, devices,
                        progress, stream)
        finally:
            remove_partials(out)
            _unlock(lock, out)
    finally:
        if started_ray:
            ray_module.shutdown()


def _run(jobs, out, resume, runner, slots, ray_module, gpus_per_job, max_retries, devices, progress,
         stream) -> list[JobResult]:
    t0 = time.time()
    remove_partials(out)  # what killed runs left: only warptex writes these
    remove_stale_temporaries(out)
    results, todo = [], []
    for index, job in enumerate(jobs):
        earlier = completed(job, out) if resume and not job.error else None
        results.append(earlier or JobResult(name=job.name, status="pending"))
        if earlier is None:
            todo.append((index, job))
    skipped = len(jobs) - len(todo)
    info = {"runner": runner, "started": t0, "wall_seconds": 0.0}
    bar = BatchProgress(len(jobs), skipped=skipped, slots=slots, stream=stream, enabled=progress)
    bar.say(f"{len(jobs)} jobs into {out}/ ({skipped} complete from an earlier run); runner {runner}")

    def summarize():
        info["wall_seconds"] = time.time() - t0
        ran = sum(r.status in ("done", "failed") for r in results)
        info["jobs_per_minute"] = 60.0 * ran / info["wall_seconds"] if info["wall_seconds"] > 0 else None
        return write_summary(out, results, info)

    def started(index, where):
        bar.started(jobs[index].name, where)

    def ended(index, result):
        results[index] = result
        bar.ended(result)
        summarize()

    summarize()
    # A job whose manifest line is wrong fails here, without a task or a device.
    for index, job in [(i, j) for i, j in todo if j.error]:
        ended(index, run_job(job, out, "none"))
    todo = [(i, j) for i, j in todo if not j.error]
    try:
        if todo and ray_module is not None:
            from .ray_runner import run_ray

            run_ray(ray_module, todo, out, gpus_per_job, max_retries, devices[0] if devices else None,
                    started, ended)
        elif todo:
            from .local import run_local

            run_local(todo, out, devices, max_retries, started, ended)
    finally:
        paths = summarize()
    bar.say(f"finished in {info['wall_seconds']:.1f} s: {bar.status()}; summary {paths['html']}")
    return results


def _devices(device) -> list[str] | None:
    if device is None:
        return None
    names = device.split(",") if isinstance(device, str) else list(device)
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise WarptexError(f"--device: no device in {device!r}")
    from ..jobs import resolve_device_arg

    return [resolve_device_arg(n) for n in names]


def _prepare_out(out, resume: bool) -> Path:
    path = Path(out)
    if path.exists():
        if not path.is_dir():
            raise WarptexError("output path exists and is not a folder", out)
        if any(path.iterdir()):
            if not resume:
                raise WarptexError("output folder is not empty (use --resume to continue the batch written there)", out)
            # --resume rewrites the summary: only in a folder a batch wrote (it writes one first).
            if not _is_batch_folder(path):
                raise WarptexError("--resume: not a warptex batch folder (it has no summary.json of a batch)", out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise WarptexError(f"cannot create the output folder: {exc.strerror or exc}", out) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise WarptexError("output folder is not writable", out)
    return path


def _is_batch_folder(path: Path) -> bool:
    import json

    try:
        summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(summary, dict) and isinstance(summary.get("jobs"), list) and "runner" in summary


def _lock(out: Path):
    """An advisory lock on the batch folder: two batches writing into one folder would remove
    each other's partial folders. The kernel drops it when the process dies."""
    import fcntl

    fd = os.open(out / LOCK, os.O_WRONLY | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise WarptexError("another warptex batch is writing into this folder", out) from None
    return fd


def _unlock(fd, out: Path) -> None:
    try:
        os.unlink(out / LOCK)
    except OSError:
        pass
    os.close(fd)
