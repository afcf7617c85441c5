"""Progress across the jobs of a batch: one plain line per finished job (done, failed, running,
queued, ETA), which reads the same on a terminal and in a farm's log."""
from __future__ import annotations

import sys
import time

from ..progress import format_duration


class BatchProgress:
    """Counts of a batch's jobs and the lines that report them on `stream` (default stderr).

    total: jobs in the batch; skipped: those already complete (--resume); slots: how many run
    at once. The ETA is the remaining jobs over the rate of jobs finished by this run.
    """

    def __init__(self, total: int, skipped: int = 0, slots: int = 1, stream=None, enabled: bool = True):
        self.total, self.skipped, self.slots = total, skipped, max(1, slots)
        self.done = self.failed = self.running = 0
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.start = time.monotonic()

    @property
    def finished(self) -> int:
        return self.done + self.failed

    @property
    def queued(self) -> int:
        return self.total - self.skipped - self.finished - self.running

    def eta(self) -> float:
        remaining = self.total - self.skipped - self.finished
        elapsed = time.monotonic() - self.start
        if remaining <= 0:
            return 0.0
        if self.finished == 0 or elapsed <= 0:
            return float("nan")
        return remaining / (self.finished / elapsed)

    def status(self) -> str:
        text = f"{self.done + self.skipped}/{self.total} done"
        if self.skipped:
            text += f" ({self.skipped} from an earlier run)"
        text += f", {self.failed} failed, {self.running} running, {self.queued} queued"
        return text + f", eta {format_duration(self.eta())}"

    def say(self, text: str) -> None:
        if self.enabled:
            self.stream.write(f"batch: {text}\n")
            self.stream.flush()

    def started(self, name: str, where: str = "") -> None:
        self.running += 1
        self.say(f"start {name}{' on ' + where if where else ''}  [{self.status()}]")

    def ended(self, result) -> None:
        self.running = max(0, self.running - 1)
        if result.status == "done":
            self.done += 1
            what = f"done  {result.name} ({result.seconds:.1f} s)"
        else:
            self.failed += 1
            what = f"FAILED {result.name}: {result.error}"
        self.say(f"{what}  [{self.status()}]")
