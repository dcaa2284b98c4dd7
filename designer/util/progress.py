"""Progress on stderr for the long steps (no dependency): a bar of counted work, and a live line
for work that cannot be counted (:class:`Activity`, silent when stderr is not a terminal)."""

from __future__ import annotations

import sys
import threading
import time

__all__ = ["Activity", "Progress"]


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


class _Clearing:
    """A text stream that takes an :class:`Activity`'s line off the terminal before each write."""

    def __init__(self, stream, activity):
        self._stream, self._activity = stream, activity

    def write(self, text):
        self._activity.interrupt()
        return self._stream.write(text)

    def __getattr__(self, name):  # everything else (flush, isatty, fileno, encoding ...) is the stream's
        return getattr(self._stream, name)


class Activity:
    """A live line on stderr while a command works with nothing else to show: what it does and the
    seconds so far (``what ... 12 s``), from ``delay`` seconds on, rewritten every ``every``
    seconds -- only when stderr is a terminal (nothing at all otherwise).

    Whatever the command itself writes to stdout or stderr first takes the line off the terminal
    (the streams are wrapped while the activity is on), and the line then stays away for
    ``delay`` seconds: a command's own output and progress bars are never overwritten.

    Use as a context manager; :meth:`say` changes ``what``.
    """

    def __init__(self, what: str, stream=None, delay: float = 2.0, every: float = 1.0):
        self.what, self.delay, self.every = what, delay, every
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._shown = 0  # the width of the line on the terminal (0: none)
        self._quiet_until = 0.0
        self._saved = None

    def say(self, what: str):
        """What the command does from now on."""
        self.what = what

    def interrupt(self):
        """Take the line off the terminal; keep it away for ``delay`` seconds."""
        with self._lock:
            self._erase()
            self._quiet_until = time.monotonic() + self.delay

    def _erase(self):
        if self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()
            self._shown = 0

    def _run(self, start: float):
        while not self._stop.wait(self.every):
            now = time.monotonic()
            with self._lock:
                if now - start < self.delay or now < self._quiet_until:
                    continue
                line = f"{self.what} ... {now - start:.0f} s"
                self.stream.write("\r" + line.ljust(self._shown))
                self.stream.flush()
                self._shown = max(self._shown, len(line))

    def __enter__(self):
        if self.tty:
            self._saved = (sys.stdout, sys.stderr)
            sys.stdout, sys.stderr = _Clearing(sys.stdout, self), _Clearing(sys.stderr, self)
            self._thread = threading.Thread(target=self._run, args=(time.monotonic(),), daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            self._stop.set()
            self._thread.join()
            sys.stdout, sys.stderr = self._saved
            with self._lock:
                self._erase()
        return False
