"""Figures without pyplot: bare matplotlib ``Figure`` objects rendered to PNG bytes.

Nothing here selects a backend or registers a figure with pyplot, so importing designer inside a
notebook leaves the user's matplotlib setup alone.
"""

from __future__ import annotations

import io

import matplotlib
from matplotlib.figure import Figure

__all__ = ["subplots", "png", "colormap", "DPI"]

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
    return matplotlib.colormaps[name]
