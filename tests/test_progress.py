"""Progress bar: in-place redraws on a terminal, a few plain lines in logs, silence when disabled."""
import io

import pytest

from warptex import progress
from warptex.progress import Progress, format_duration, format_value


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def clock(monkeypatch):
    """A settable clock replacing the module's time source: clock[0] is "now" in seconds."""
    now = [1000.0]
    monkeypatch.setattr(progress, "_now", lambda: now[0])
    return now


def test_format_value_is_compact():
    assert format_value(0.0123) == "1.23e-02"
    assert format_value(1.23) == "1.23"
    assert format_value(31.25) == "31.25"
    assert format_value(12345.0) == "1.23e+04"
    assert format_value(0.0) == "0"
    assert format_value(7) == "7"
    assert format_value("warm-up") == "warm-up"
    assert format_value(True) == "True"
    np = pytest.importorskip("numpy")
    assert format_value(np.float32(0.5)) == "0.5" and format_value(np.int64(3)) == "3"


def test_format_duration():
    assert format_duration(3.2) == "3s"
    assert format_duration(125) == "2m05s"
    assert format_duration(7260) == "2h01m"


def test_log_stream_prints_every_ten_percent(clock):
    stream = io.StringIO()
    with Progress(400, desc="optimize", stream=stream) as bar:
        for i in range(400):
            clock[0] += 0.02
            bar.update(phase="warm-up" if i < 200 else "refine", loss=0.0123)
    lines = stream.getvalue().splitlines()
    assert "\r" not in stream.getvalue()
    assert len(lines) == 10  # 10%, 20%, ... 90%, then the final line on close
    assert lines[0].startswith("optimize [##------------------] 40/400")
    assert "50 steps/s" in lines[0] and "phase=warm-up loss=1.23e-02" in lines[0] and "eta 7s" in lines[0]
    assert "phase=refine" in lines[-2]
    assert lines[-1].startswith("optimize [####################] 400/400") and "done in 8s" in lines[-1]


def test_log_stream_heartbeat_for_slow_work(clock):
    stream = io.StringIO()
    with Progress(1000, stream=stream) as bar:
        for _ in range(3):
            clock[0] += 61
            bar.update()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 4 and "61 s/step" in lines[0]


def test_terminal_redraws_in_place_at_most_ten_times_a_second(clock):
    stream = FakeTerminal()
    with Progress(1000, desc="fit", stream=stream) as bar:
        for _ in range(1000):
            clock[0] += 0.001  # 1000 steps in one second
            bar.update(loss=2.5)
    text = stream.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    redraws = text.count("\r")
    assert 2 <= redraws <= 13  # ~10 in the second, the last step and the close
    final = text.rstrip("\n").split("\r")[-1]
    assert final.startswith("fit [####################] 1000/1000  1000 steps/s  loss=2.5  done in 1s")
    middle = text.split("\r")[5]
    assert "eta" in middle and "/1000" in middle


def test_terminal_padding_erases_a_longer_previous_line(clock):
    stream = FakeTerminal()
    bar = Progress(10, stream=stream)
    clock[0] += 1
    bar.update(phase="a-very-long-phase-name")
    clock[0] += 1
    bar.update(phase=None)  # None removes the field
    last = stream.getvalue().split("\r")[-1]
    first = stream.getvalue().split("\r")[1]
    assert "phase" not in last and len(last) >= len(first)
    bar.write("a message")
    assert "a message\n" in stream.getvalue()
    bar.close()
    bar.close()  # idempotent
    assert stream.getvalue().count("\n") == 2


def test_interrupted_run_says_stopped(clock):
    stream = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        with Progress(100, stream=stream) as bar:
            clock[0] += 3
            bar.update(5)
            raise KeyboardInterrupt
    assert stream.getvalue().endswith("5/100  1.67 steps/s  stopped after 3s\n")


def test_unknown_total_shows_count(clock):
    stream = io.StringIO()
    with Progress(None, stream=stream) as bar:
        for _ in range(5):
            clock[0] += 0.4
            bar.update()
    assert stream.getvalue().splitlines() == ["5 steps  2.5 steps/s  done in 2s"]


def test_disabled_is_silent_but_counts(clock):
    stream = FakeTerminal()
    with Progress(10, stream=stream, enabled=False) as bar:
        for _ in range(10):
            clock[0] += 1
            bar.update(loss=1.0)
        bar.write("hidden")
    assert stream.getvalue() == ""
    assert bar.n == 10 and bar.fields == {"loss": 1.0}


def test_rate_uses_recent_steps(clock):
    bar = Progress(100, stream=io.StringIO())
    clock[0] += 30  # a slow first step (JIT compilation) must not dominate the rate for long
    bar.update()
    for _ in range(60):
        clock[0] += 0.1
        bar.update()
    assert bar.rate() == pytest.approx(10.0, rel=0.05)
