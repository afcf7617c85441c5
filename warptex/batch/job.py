"""One job of a batch, isolated: the `warptex optimize` code path run into a private partial
folder, a completion marker written last, then the folder renamed into place.

So `OUT/<name>/` either holds a job's complete results (with `job.json`) or does not exist; a job
killed partway leaves only a hidden `.warptex-partial-*` folder, which the next run removes.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import socket
import time
import traceback
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import WarptexError
from .manifest import Job, option_argv, optimize_parser

MARKER = "job.json"  # the completion marker: the last file a job writes
PARTIAL_PREFIX = ".warptex-partial-"


@dataclass
class JobResult:
    """What became of one job.

    status: 'done' (ran now), 'skipped' (complete from an earlier run, --resume), 'failed',
        'pending' (not run: the batch was interrupted).
    error: the one-line problem of a failed job (`FILE: problem`).
    seconds: wall time of the job (its last attempt), from reading the inputs to the marker.
    attempts: how many times it ran (retries after unexpected errors; None under Ray, which
        retries by itself).
    device: the Warp device it ran on; gpu_ids: the GPUs Ray gave it (empty without Ray).
    figures: quality figures from its history (loss_start, loss_end, objective_end, steps,
        optimize_seconds).
    out: its folder (None unless done or skipped); warnings: warptex's warnings (resized targets).
    started, finished: Unix times; host: the machine it ran on.
    """

    name: str
    status: str
    error: str | None = None
    seconds: float | None = None
    attempts: int | None = None
    device: str | None = None
    gpu_ids: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    out: str | None = None
    warnings: list = field(default_factory=list)
    started: float | None = None
    finished: float | None = None
    host: str | None = None
    traceback: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


class UnexpectedJobError(RuntimeError):
    """A job failed by no fault of its inputs (a bug, a lost device): worth a retry."""


def read_marker(folder: Path) -> dict | None:
    """The marker of a complete job folder, or None when there is none (or it is not ours)."""
    try:
        marker = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(marker, dict) or marker.get("status") != "done" or "spec" not in marker:
        return None
    return marker


def completed(job: Job, out_root) -> JobResult | None:
    """The earlier run's result when `job` is complete under `out_root` with the same spec."""
    folder = Path(out_root) / job.name
    marker = read_marker(folder)
    if marker is None or marker["spec"] != json.loads(json.dumps(job.spec())):
        return None
    result = JobResult(**{k: v for k, v in marker.get("result", {}).items() if k in JobResult.__dataclass_fields__})
    result.status, result.out, result.name = "skipped", str(folder), job.name
    return result


def history_figures(history: dict) -> dict:
    """Quality figures of a job from its history.json: the first and last logged loss (mean
    squared RGB error against the warped targets), the last objective, the steps and seconds."""
    steps, loss = history.get("step") or [], history.get("loss") or []
    objective, seconds = history.get("objective") or [], history.get("seconds") or []
    return {"steps": (steps[-1] + 1) if steps else 0,
            "loss_start": loss[0] if loss else None, "loss_end": loss[-1] if loss else None,
            "objective_end": objective[-1] if objective else None,
            "optimize_seconds": seconds[-1] if seconds else None}


def _optimize_args(job: Job, out: Path, device: str):
    argv = ["optimize", job.asset, "--cameras", job.cameras, "--out", str(out), "--device", device, "--quiet"]
    try:
        args = optimize_parser().parse_args(argv + option_argv(job.options))
    except WarptexError as exc:
        raise WarptexError(f"{exc.problem}", job.source) from None
    args.argv = argv + option_argv(job.options)  # the report's "command": the job as one optimize
    return args


def _new_partial(out_root: Path, name: str) -> Path:
    for attempt in range(1000):
        candidate = out_root / f"{PARTIAL_PREFIX}{name}-{socket.gethostname()}-{os.getpid()}-{attempt}"
        try:
            candidate.mkdir()  # plain mkdir: the user's umask applies, as for any folder
            return candidate
        except FileExistsError:
            continue
    raise WarptexError("no free name for a partial folder", out_root)


def _install(partial: Path, final: Path) -> None:
    """Rename the finished partial folder onto `final`. An existing `final` is replaced only when
    it is a job folder warptex wrote (it has a marker): nothing else is ever overwritten."""
    if final.exists() or final.is_symlink():
        if not final.is_dir() or final.is_symlink() or read_marker(final) is None:
            raise WarptexError("exists and was not written by warptex batch (move it away or rename the job)", final)
        old = final.with_name(f"{PARTIAL_PREFIX}{final.name}-old-{os.getpid()}-{time.time_ns()}")
        os.replace(final, old)
        os.replace(partial, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(partial, final)


def run_job(job: Job, out_root, device: str, gpu_ids=()) -> JobResult:
    """Run `job` on the Warp `device` into `out_root/<job.name>/`.

    A bad input (WarptexError), or an OSError of the output (disk full), returns a 'failed'
    result with its one-line error and leaves nothing behind. Any other exception is raised as
    UnexpectedJobError (the runners retry those); Ctrl-C is raised as KeyboardInterrupt.
    """
    from ..jobs import optimize_job, write_json

    out_root = Path(out_root)
    started = time.time()
    result = JobResult(name=job.name, status="failed", device=device, gpu_ids=list(gpu_ids),
                       started=started, host=socket.gethostname())
    if job.error:
        result.error, result.finished, result.seconds, result.device = job.error, started, 0.0, None
        return result
    final = out_root / job.name
    partial = None
    log = io.StringIO()
    try:
        if (final.exists() or final.is_symlink()) and read_marker(final) is None:
            raise WarptexError("exists and was not written by warptex batch (move it away or rename the job)", final)
        args = _optimize_args(job, out_root / job.name, device)
        partial = _new_partial(out_root, job.name)
        args.out = str(partial)
        with contextlib.redirect_stdout(log), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = optimize_job(args)
        if code == 130:
            raise KeyboardInterrupt
        result.warnings = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        history = json.loads((partial / "history.json").read_text(encoding="utf-8"))
        result.figures = history_figures(history)
        result.status, result.out = "done", str(final)
        result.finished = time.time()
        result.seconds = result.finished - started
        # Written last: its presence is what makes the job complete.
        write_json(partial / MARKER, {"status": "done", "spec": job.spec(), "result": result.to_dict()})
        _install(partial, final)
        partial = None
        return result
    except WarptexError as exc:
        # The optimize job names the cameras file for its errors without a file; the manifest
        # line is what the user must look at for an option's error.
        result.error = str(exc) if exc.path else f"{job.source}: {exc.problem}"
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        result.error = f"{where}{exc.strerror or exc}"
    except KeyboardInterrupt:
        raise
    except Exception as exc:
        raise UnexpectedJobError(f"{type(exc).__name__}: {exc}".splitlines()[0]) from exc
    finally:
        if partial is not None:
            shutil.rmtree(partial, ignore_errors=True)
    result.status, result.out = "failed", None
    result.finished = time.time()
    result.seconds = result.finished - started
    return result


def failed_result(job: Job, error: str, device=None, attempts=None, exc: BaseException | None = None) -> JobResult:
    """A failed result for a job that raised (after its retries) or whose worker died."""
    now = time.time()
    tb = None
    if exc is not None:
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return JobResult(name=job.name, status="failed", error=error, device=device, attempts=attempts,
                     started=None, finished=now, host=socket.gethostname(), traceback=tb)


def remove_partials(out_root) -> None:
    """Remove the partial folders that killed runs left in `out_root` (only warptex makes them)."""
    out_root = Path(out_root)
    if not out_root.is_dir():
        return
    for entry in out_root.iterdir():
        if entry.name.startswith(PARTIAL_PREFIX) and entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
