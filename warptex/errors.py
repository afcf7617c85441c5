"""The one exception type users see: a clear message naming the file and the problem."""
from __future__ import annotations


class WarptexError(ValueError):
    """Bad input: the message names the file (when there is one) and what is wrong with it."""

    def __init__(self, problem: str, path: str | None = None):
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)
