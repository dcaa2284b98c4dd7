"""Figures without pyplot: bare matplotlib ``Figure`` objects rendered to PNG bytes.

Nothing here selects a backend or registers a figure with pyplot, so importing designer inside a
notebook leaves the user's matplotlib setup alone.
"""

from __future__ import annotations

import io
import multiprocessing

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


class Rendering:
    """Figures being drawn in forked processes while the caller goes on (:func:`start_render`)."""

    def __init__(self, jobs, workers: int = 2):
        global _JOBS
        self._jobs = list(jobs)
        self._pool = self._async = None
        if workers > 1 and len(self._jobs) > 1 and "fork" in multiprocessing.get_all_start_methods():
            _JOBS = self._jobs
            try:  # the workers are forked here, each with its copy of the jobs
                self._pool = multiprocessing.get_context("fork").Pool(min(workers, len(self._jobs)))
            finally:
                _JOBS = []
            self._async = self._pool.map_async(_render, range(len(self._jobs)))

    def result(self) -> list[bytes]:
        """PNG bytes of each job, in order (drawn here, one after the other, without fork)."""
        if self._pool is None:
            return [png(fn(*args)) for fn, args in self._jobs]
        try:
            return self._async.get()
        finally:
            self._pool.close()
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
