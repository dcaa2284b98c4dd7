"""The sweep's figures: the distribution of l2 and of max |u| per law, and the stable fraction
over the grid (a curve over one axis, a map over two)."""

from __future__ import annotations

import math

import numpy as np

from ..laws import style
from ..util.figures import subplots

__all__ = ["figure_jobs", "CAPTIONS"]


def _finite(values):
    return np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def _histogram(rows_by_law, metric, xlabel, title):
    def build():
        from matplotlib.ticker import MaxNLocator  # drawn in a figure worker: matplotlib loads there

        fig, ax = subplots(figsize=(8.5, 4.0))
        vals = {law: _finite(r[metric] for r in rows) for law, rows in rows_by_law.items()}
        allv = np.concatenate([v for v in vals.values() if len(v)]) if any(len(v) for v in vals.values()) else None
        if allv is not None and allv.min() > 0 and allv.max() / allv.min() > 30:
            bins = np.logspace(np.log10(allv.min()), np.log10(allv.max()), 40)
            ax.set_xscale("log")
        else:
            bins = 40
        for law, v in vals.items():
            if len(v):
                label, colour, _ = style(law)
                ax.hist(v, bins=bins, histtype="step", color=colour, lw=1.2, label=f"{label} ({len(v)} runs)")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("runs")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # a count has no half runs
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # outside the axes: it never covers a bar
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        fig.tight_layout()
        return fig

    return build


def _grid_figure(axes, grid_summary, law):
    def build():
        fig, ax = subplots(figsize=(7.0, 4.5))
        frac = np.array([g["laws"][law]["stable_fraction"] for g in grid_summary], dtype=float)
        if len(axes) == 1:
            ax.plot(axes[0].values, frac, "o-", color=style(law)[1])
            ax.set_xlabel(axes[0].name)
            ax.set_ylabel("stable fraction")
            ax.set_ylim(-0.05, 1.05)
            ax.grid(True, alpha=0.3)
        else:
            a, b = axes[0], axes[1]
            # points are crossed a-major; a third axis (if any) is shown at its first value
            stride = int(np.prod([len(x.values) for x in axes[2:]])) if len(axes) > 2 else 1
            m = frac[::stride].reshape(len(a.values), len(b.values))
            im = ax.pcolormesh(b.values, a.values, m, vmin=0.0, vmax=1.0, cmap="viridis", shading="nearest")
            fig.colorbar(im, ax=ax, label="stable fraction")
            ax.set_xlabel(b.name)
            ax.set_ylabel(a.name)
        ax.set_title(f"Stable fraction over the grid ({style(law)[0]})", fontsize=10)
        fig.tight_layout()
        return fig

    return build


#: file -> caption (what to look for), for the report
CAPTIONS = {
    "sweep_l2.png": "How l2(e1) spreads over the drawn plants, per law: a long right tail is a design that "
                    "degrades on some plants; the worst draw is named in the table.",
    "sweep_max_u.png": "How the peak control effort spreads over the drawn plants: compare it with the actuator's "
                       "limits.",
    "sweep_grid.png": "The stable fraction over the gain grid: choose gains well inside the bright region.",
}


def figure_jobs(rows_by_law, axes, grid_summary, main_law) -> list:
    """``[(file name, builder)]`` of the sweep's figures."""
    jobs = [("sweep_l2.png", _histogram(rows_by_law, "l2", "l2(e1)", "Distribution of l2(e1) over the runs")),
            ("sweep_max_u.png", _histogram(rows_by_law, "max_abs_u", "max |u|", "Distribution of max |u| over the runs"))]
    if axes:
        jobs.append(("sweep_grid.png", _grid_figure(axes, grid_summary, main_law)))
    return jobs
