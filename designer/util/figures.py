"""Figures without pyplot: bare matplotlib ``Figure`` objects rendered to PNG bytes.

Nothing here selects a backend or registers a figure with pyplot, so importing designer inside a
notebook leaves the user's matplotlib setup alone.
"""

from __future__ import annotations

import ctypes
import io
import multiprocessing
import os
import signal
import sys

import matplotlib
from matplotlib.figure import Figure

__all__ = ["subplots", "png", "colormap", "render_all", "start_render", "Rendering", "DPI"]

DPI = 110


def subplots(*args, figsize=None, dpi=None, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots``, on a figure pyplot does not know."""
    fig = Figure(figsize=figsize, dpi=dpi)
    return fig, fig.subplots(*args, **kwargs)


def png(fig: Figure, dpi: int = DPI) -> bytes:
    """The figure as PNG bytes, without a timestamp or software tag (same figure, same bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


def colormap(name: str):
    """The named matplotlib colormap (without pyplot)."""
    return matplotlib.colormaps[name]


#: the figure jobs of the pool being forked (the workers read their copy)
_JOBS: list = []


def _render(i: int) -> bytes:
    fn, args = _JOBS[i]
    return png(fn(*args))


#: prctl(2)'s PR_SET_PDEATHSIG (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


def _worker_init(parent: int) -> None:
    """A figure worker leaves the interrupt to its parent (which then ends the pool): a Ctrl-C
    that reached a worker would otherwise be lost in it, or leave it drawing after the parent
    is gone; it also dies with its parent, whatever ends the parent, and never holds the
    caller's pipes open (its output goes nowhere: only the PNG bytes come back)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent was gone before the death signal was armed
        os._exit(1)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)


class Rendering:
    """Figures being drawn in forked processes while the caller goes on (:func:`start_render`)."""

    def __init__(self, jobs, workers: int = 2):
        global _JOBS
        self._jobs = list(jobs)
        self._pool = self._async = None
        if workers > 1 and len(self._jobs) > 1 and "fork" in multiprocessing.get_all_start_methods():
            _JOBS = self._jobs
            try:  # the workers are forked here, each with its copy of the jobs
                self._pool = multiprocessing.get_context("fork").Pool(min(workers, len(self._jobs)),
                                                                      initializer=_worker_init,
                                                                      initargs=(os.getpid(),))
            finally:
                _JOBS = []
            self._async = self._pool.map_async(_render, range(len(self._jobs)))

    def result(self) -> list[bytes]:
        """PNG bytes of each job, in order (drawn here, one after the other, without fork)."""
        if self._pool is None:
            return [png(fn(*args)) for fn, args in self._jobs]
        try:
            out = self._async.get()
        except BaseException:  # an interrupt or an error: no worker outlives the call
            self.cancel()
            raise
        self._pool.close()
        self._pool.join()
        return out

    def cancel(self) -> None:
        """End the workers now (nothing is drawn any more)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()


def start_render(jobs, workers: int = 2) -> Rendering:
    """Start drawing ``fn(*args)`` for each ``(fn, args)`` of ``jobs`` in ``workers`` forked
    processes (matplotlib is single-threaded; only an index and the bytes cross the process
    boundary) and return at once; :meth:`Rendering.result` collects the PNG bytes."""
    return Rendering(jobs, workers)


def render_all(jobs, workers: int = 2) -> list[bytes]:
    """PNG bytes of ``fn(*args)`` for each ``(fn, args)`` of ``jobs``, in order
    (:func:`start_render`, waited for)."""
    return start_render(jobs, workers).result()
