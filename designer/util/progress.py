"""A minimal progress bar on stderr for the long steps (no dependency; silent when not a tty)."""

from __future__ import annotations

import sys


class Progress:
    """``label [####----] done/total what`` on one line of a terminal (one line per step otherwise)."""

    def __init__(self, total: int, label: str, stream=None, width: int = 24):
        self.total, self.label, self.width = max(total, 1), label, width
        self.stream = stream or sys.stderr
        self.done = 0
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._tenth = -1  # off a terminal, a line per tenth of the work at most

    def step(self, what: str = ""):
        """One more unit done."""
        self.advance(1, what)

    def advance(self, n: int, what: str = ""):
        """``n`` more units done."""
        self.done = min(self.total, self.done + n)
        filled = int(self.width * self.done / self.total)
        bar = "#" * filled + "-" * (self.width - filled)
        line = f"{self.label} [{bar}] {self.done}/{self.total} {what}"
        if self.tty:
            end = "\n" if self.done >= self.total else ""
            self.stream.write("\r" + line.ljust(78) + end)
        else:
            tenth = 10 * self.done // self.total
            if self.total > 20 and tenth == self._tenth:
                return
            self._tenth = tenth
            self.stream.write(line + "\n")
        self.stream.flush()
