"""A dependency-free progress bar: redrawn in place on a terminal, a few plain lines in logs."""
from __future__ import annotations

import math
import shutil
import sys
import time
from collections import deque

_now = time.monotonic  # module-level so tests can substitute a fake clock
REDRAW_INTERVAL_S = 0.1  # terminals: at most ~10 redraws per second
LOG_LINES = 10  # logs: one line per 10% of the total ...
LOG_HEARTBEAT_S = 60.0  # ... or per minute, so CI never sees a long silence
RATE_WINDOW_S = 5.0  # the rate is measured over recent steps, not since start (JIT warm-up skews it)
BAR_WIDTH = 20


def format_value(value) -> str:
    """Compact text of a field value: floats in 4 significant digits or 3-digit scientific."""
    kind = getattr(getattr(value, "dtype", None), "kind", "")
    if isinstance(value, (str, bool)) or value is None or kind == "b":
        return str(value)
    if isinstance(value, int) or kind in ("i", "u"):
        return str(int(value))
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    if number == 0 or not math.isfinite(number):
        return f"{number:g}"
    if 0.1 <= abs(number) < 1000:
        return f"{number:.4g}"
    return f"{number:.2e}"


def format_duration(seconds: float) -> str:
    """'42s', '3m05s', '2h07m'."""
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0, round(seconds))
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"


class Progress:
    """Progress of `total` steps (None or 0: unknown), written to `stream` (default sys.stderr).

    Use as a context manager and call `update(n=1, **fields)`; fields (phase="warm-up",
    loss=0.0123) persist until changed, None removes one. The line reads
    `desc [#####---------------] 123/400  45.6 steps/s  phase=warm-up loss=1.23e-02  eta 6s`.
    On a terminal it is redrawn in place at most ~10 times/s; elsewhere a plain line is printed
    every ~10% (or every minute) and a final one on close. enabled=False prints nothing (None,
    the default, means on; callers pass their --quiet flag through).
    """

    def __init__(self, total: int | None, desc: str = "", stream=None, enabled: bool | None = None,
                 unit: str = "steps"):
        self.total = int(total) if total else 0
        self.desc = desc
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled is not False
        self.n = 0
        self.fields: dict = {}
        self.start = _now()
        self._samples = deque([(self.start, 0)])
        self._last_draw = -math.inf
        self._last_log_bucket = 0
        self._last_log_time = self.start
        self._drawn_width = 0
        self._closed = False
        self._tty = self.enabled and _is_tty(self.stream)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def elapsed(self) -> float:
        """Seconds since the bar was created."""
        return _now() - self.start

    def rate(self) -> float:
        """Steps per second over the last few seconds (0 before any step)."""
        now = _now()
        t0, n0 = self._samples[0]
        if now - t0 <= 0 or self.n == n0:
            return 0.0
        return (self.n - n0) / (now - t0)

    def update(self, n: int = 1, **fields) -> None:
        """Advance by n steps and merge `fields` into the shown ones (value None removes a field)."""
        self.n += n
        for key, value in fields.items():
            if value is None:
                self.fields.pop(key, None)
            else:
                self.fields[key] = value
        now = _now()
        if now - self._samples[-1][0] >= REDRAW_INTERVAL_S:
            self._samples.append((now, self.n))
            while len(self._samples) > 2 and now - self._samples[1][0] >= RATE_WINDOW_S:
                self._samples.popleft()
        if not self.enabled or self._closed:
            return
        if self._tty:
            finished = self.total and self.n >= self.total
            if now - self._last_draw >= REDRAW_INTERVAL_S or finished:
                self._draw(now)
        else:
            if self.total and self.n >= self.total:
                return  # close() prints the final line, with the total time
            bucket = self.n * LOG_LINES // self.total if self.total else 0
            if bucket > self._last_log_bucket or now - self._last_log_time >= LOG_HEARTBEAT_S:
                self._log(now, bucket)

    def write(self, text: str) -> None:
        """Print a message on its own line without garbling the bar."""
        if not self.enabled:
            return
        if self._tty and self._drawn_width:
            self.stream.write("\r" + " " * self._drawn_width + "\r")
            self._drawn_width = 0
        self.stream.write(text.rstrip("\n") + "\n")
        if self._tty and not self._closed:
            self._draw(_now())
        self.stream.flush()

    def close(self) -> None:
        """Write the final state and end the line; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        if not self.enabled:
            return
        now = _now()
        if self._tty:
            self._draw(now, final=True)
            self.stream.write("\n")
        else:
            self.stream.write(self.line(final=True) + "\n")
        self.stream.flush()

    def line(self, final: bool = False) -> str:
        """The text of the bar right now."""
        parts = [self.desc] if self.desc else []
        if self.total:
            filled = min(BAR_WIDTH, int(BAR_WIDTH * self.n / self.total))
            parts.append(f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {self.n}/{self.total}")
        else:
            parts.append(f"{self.n} {self.unit}")
        text = " ".join(parts)
        rate = self.n / self.elapsed if final and self.elapsed > 0 else self.rate()
        if rate >= 100:
            text += f"  {rate:.0f} {self.unit}/s"
        elif rate >= 1:
            text += f"  {rate:.3g} {self.unit}/s"
        elif rate > 0:  # slow steps read better as seconds per step
            text += f"  {1 / rate:.3g} s/{self.unit.rstrip('s') or self.unit}"
        if self.fields:
            text += "  " + " ".join(f"{key}={format_value(value)}" for key, value in self.fields.items())
        if final:
            ended = "stopped after" if self.total and self.n < self.total else "done in"
            text += f"  {ended} {format_duration(self.elapsed)}"
        elif self.total and rate > 0 and self.n < self.total:
            text += f"  eta {format_duration((self.total - self.n) / rate)}"
        return text

    def _draw(self, now: float, final: bool = False) -> None:
        text = self.line(final=final)
        columns = shutil.get_terminal_size(fallback=(120, 24)).columns
        # A line longer than the terminal wraps, and '\r' would then only rewrite its last row.
        text = text[: max(10, columns - 1)]
        padding = " " * max(0, self._drawn_width - len(text))
        self.stream.write("\r" + text + padding)
        self.stream.flush()
        self._drawn_width = len(text)
        self._last_draw = now

    def _log(self, now: float, bucket: int) -> None:
        self.stream.write(self.line() + "\n")
        self.stream.flush()
        self._last_log_bucket = max(bucket, self._last_log_bucket)
        self._last_log_time = now


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except Exception:  # closed or exotic streams: treat as a log
        return False
