"""Figures without pyplot: bare matplotlib ``Figure`` objects rendered to PNG bytes.

Nothing here selects a backend or registers a figure with pyplot, so importing designer inside a
notebook leaves the user's matplotlib setup alone.
"""

from __future__ import annotations

import io
import multiprocessing

import matplotlib
from matplotlib.figure import Figure

__all__ = ["subplots", "png", "colormap", "render_all", "DPI"]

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


#: the figure jobs of the running :func:`render_all` (read by the forked workers)
_JOBS: list = []


def _render(i: int) -> bytes:
    fn, args = _JOBS[i]
    return png(fn(*args))


def render_all(jobs, workers: int = 2) -> list[bytes]:
    """PNG bytes of ``fn(*args)`` for each ``(fn, args)`` of ``jobs``, in order.

    The figures are independent and matplotlib is single-threaded, so they are drawn in
    ``workers`` forked processes (only an index and the bytes cross the process boundary); where
    fork is unavailable, one after the other."""
    global _JOBS
    jobs = list(jobs)
    if workers <= 1 or len(jobs) < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [png(fn(*args)) for fn, args in jobs]
    _JOBS = jobs
    try:
        with multiprocessing.get_context("fork").Pool(min(workers, len(jobs))) as pool:
            return pool.map(_render, range(len(jobs)))
    finally:
        _JOBS = []
