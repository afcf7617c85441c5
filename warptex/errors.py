"""The one exception type users see: a clear message naming the file and the problem."""
from __future__ import annotations


class WarptexError(ValueError):
    """Bad input: the message names the file (when there is one) and what is wrong with it."""

    def __init__(self, problem: str, path: str | None = None):
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)


def printable(text: str) -> str:
    """`text` with control characters escaped (a newline, an escape sequence or a carriage return
    in a file name must not break the one-line message or drive the terminal)."""
    return "".join(ch if ch.isprintable() or ch == " " else _escape(ch) for ch in str(text))


def _escape(ch: str) -> str:
    code = ord(ch)
    return {"\n": "\\n", "\r": "\\r", "\t": "\\t"}.get(ch) or (f"\\x{code:02x}" if code < 256 else f"\\u{code:04x}")
