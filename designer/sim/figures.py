"""Figures 1-10 of Section V, in the paper's colours, from the engine's logs.

Curves are drawn from min/max envelopes of bins of samples (as an oscilloscope does), not from
every n-th sample: decimating a signal that chatters at the sample rate would alias it into a
smooth curve and hide exactly what the comparison is about.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..laws import style
from ..util.figures import start_render, subplots

MAX_POINTS = 4000

FIGURES = (
    ("fig01_x.png", "Position x (simulation)"),
    ("fig02_y.png", "Velocity y (simulation)"),
    ("fig03_phase.png", "Phase portrait e1 vs e2 (simulation)"),
    ("fig04_e1.png", "Position error e1 (simulation)"),
    ("fig05_e2.png", "Velocity error e2 (simulation)"),
    ("fig06_u.png", "Control signal u (simulation)"),
    ("fig07_sigma.png", "Sliding variable sigma (simulation)"),
    ("fig08_w_hat.png", "Estimated perturbation w_hat against w (simulation)"),
    ("fig09_energy.png", "Energy integral of u^2 dt (simulation)"),
    ("fig10_l2.png", "Performance index l2(e1) (simulation)"),
)


def envelope(t, v, max_points=MAX_POINTS):
    """(t, v) reduced to at most ``max_points`` by keeping each bin's min and max."""
    n = len(t)
    if n <= max_points:
        return t, v
    m = int(np.ceil(2 * n / max_points))
    k = n // m
    tb = t[: k * m].reshape(k, m)
    vb = v[: k * m].reshape(k, m)
    lo, hi = vb.min(axis=1), vb.max(axis=1)
    tt = np.repeat(tb[:, 0], 2)
    vv = np.empty(2 * k)
    vv[0::2], vv[1::2] = lo, hi
    return tt, vv


def _axes(title, xlabel, ylabel):
    fig, ax = subplots(figsize=(7.5, 3.8), dpi=110)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _robust_limits(ax, values):
    """Zoom the y axis on the range after the first 5 % of the run; say so when peaks are cut."""
    values = values[np.isfinite(values)]
    if not len(values):
        return
    lo, hi = np.percentile(values, [0.2, 99.8])
    pad = 0.15 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
    full_lo, full_hi = ax.get_ylim()
    new_lo, new_hi = lo - pad, hi + pad
    if new_lo > full_lo or new_hi < full_hi:
        ax.set_ylim(max(new_lo, full_lo), min(new_hi, full_hi))
        ax.annotate(f"y zoomed on the steady range; full range [{full_lo:.3g}, {full_hi:.3g}]",
                    (0.01, 0.02), xycoords="axes fraction", fontsize=7, color="gray")  # fmt: skip


def _finish(fig, ax, legend=True):
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


class PendingFigures:
    """Figures being drawn in the background (:func:`start`); :meth:`write` writes the PNGs."""

    def __init__(self, jobs):
        self.names = [n for n, _ in jobs]
        self._rendering = start_render([(build, ()) for _, build in jobs])

    def write(self, out_dir) -> list[str]:
        """Wait for the figures, write them into ``out_dir``; returns the file names."""
        for name, data in zip(self.names, self._rendering.result()):
            (Path(out_dir) / name).write_bytes(data)
        return self.names


def start(jobs) -> PendingFigures:
    """Start drawing ``[(file name, figure builder)]`` in forked processes."""
    return PendingFigures(jobs)


def _write(out_dir, jobs) -> list[str]:
    """Draw ``[(file name, figure builder)]`` in parallel and write the PNGs; returns the names."""
    return start(jobs).write(out_dir)


def write_figures(runs, out_dir, unit_x="m", unit_u="") -> list[str]:
    """Figures 1-10 of ``runs`` (see :func:`figure_jobs`) into ``out_dir``; returns file names."""
    return _write(out_dir, figure_jobs(runs, unit_x, unit_u))


def figure_jobs(runs, unit_x="m", unit_u="") -> list:
    """``[(file name, builder)]`` of Figures 1-10; runs: list of (key, columns, log, metrics,
    has_sigma, has_estimate)."""
    first_cols, first_log = runs[0][1], runs[0][2]
    c0 = {c: i for i, c in enumerate(first_cols)}
    t0 = first_log[:, c0["t"]]
    jobs = []

    def series(name, ylabel, fname, title, ref_col=None, which=lambda r: True, robust=False):
        def build():
            fig, ax = _axes(title, "time t [s]", ylabel)
            tail = []
            if ref_col is not None:
                ax.plot(*envelope(t0, first_log[:, c0[ref_col]]), "k--", lw=1.2,
                        label="reference" if ref_col != "w" else "w")  # fmt: skip
            for key, cols, log, _m, has_sigma, has_est in runs:
                if not which((key, has_sigma, has_est)):
                    continue
                c = {cc: i for i, cc in enumerate(cols)}
                lab, col, ls = style(key)
                ax.plot(*envelope(log[:, c["t"]], log[:, c[name]]), color=col, ls=ls, lw=1.0, label=lab)
                tail.append(log[len(log) // 20 :, c[name]])
            if robust and tail:
                _robust_limits(ax, np.concatenate(tail))
            return _finish(fig, ax)

        jobs.append((fname, build))

    def phase():
        fig, ax = _axes(FIGURES[2][1], f"e1 [{unit_x}]", f"e2 [{unit_x}/s]")
        for key, cols, log, _m, _s, _e in runs:
            c = {cc: i for i, cc in enumerate(cols)}
            lab, col, ls = style(key)
            step = max(1, len(log) // (4 * MAX_POINTS))
            ax.plot(log[::step, c["e1"]], log[::step, c["e2"]], color=col, ls=ls, lw=0.9, label=lab)
        return _finish(fig, ax)

    def energy():
        fig, ax = _axes(FIGURES[8][1], "time t [s]", "integral of u^2 dt")
        for key, cols, log, _m, _s, _e in runs:
            c = {cc: i for i, cc in enumerate(cols)}
            lab, col, ls = style(key)
            ts = log[1, c["t"]] - log[0, c["t"]] if len(log) > 1 else 1.0
            ax.plot(*envelope(log[:, c["t"]], np.cumsum(log[:, c["u"]] ** 2) * ts), color=col, ls=ls, lw=1.0, label=lab)
        return _finish(fig, ax)

    def l2():
        fig, ax = _axes(FIGURES[9][1], "", f"l2(e1) [{unit_x}]")
        keys = [r[0] for r in runs]
        vals = [r[3]["l2"] for r in runs]
        bars = ax.bar(range(len(keys)), vals, color=[style(k)[1] for k in keys], edgecolor="black", lw=0.5)
        ax.set_xticks(range(len(keys)), [style(k)[0] for k in keys], rotation=20, ha="right", fontsize=8)
        for b, v in zip(bars, vals):
            ax.annotate(f"{v:.3g}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
        return _finish(fig, ax, legend=False)

    series("x", f"x [{unit_x}]", "fig01_x.png", FIGURES[0][1], ref_col="xd")
    series("y", f"y [{unit_x}/s]", "fig02_y.png", FIGURES[1][1], ref_col="xd_dot")
    jobs.append(("fig03_phase.png", phase))
    series("e1", f"e1 [{unit_x}]", "fig04_e1.png", FIGURES[3][1])
    series("e2", f"e2 [{unit_x}/s]", "fig05_e2.png", FIGURES[4][1], robust=True)
    series("u", f"u {unit_u}".strip(), "fig06_u.png", FIGURES[5][1], robust=True)
    series("sigma", "sigma", "fig07_sigma.png", FIGURES[6][1], which=lambda r: r[1], robust=True)
    series("w_hat", f"w, w_hat [{unit_x}/s^2]", "fig08_w_hat.png", FIGURES[7][1], ref_col="w", which=lambda r: r[2],
           robust=True)  # fmt: skip
    jobs.append(("fig09_energy.png", energy))
    jobs.append(("fig10_l2.png", l2))
    return jobs


RIG_FIGURES = (
    ("fig12_x.png", "Position x and reference x_d (simulated rig)"),
    ("fig13_e1.png", "Position error e1 (simulated rig)"),
    ("fig16_u_volts.png", "Control signal: valve command in volts (simulated rig)"),
    ("fig17_w_hat.png", "Estimated disturbance w_hat against the lumped w (simulated rig)"),
    ("fig_velocity.png", "True velocity and the differentiator's estimate (simulated rig)"),
)


def write_rig_figures(run, out_dir, spec) -> list[str]:
    """The experiment's figures (see :func:`rig_figure_jobs`) into ``out_dir``; returns file names."""
    return _write(out_dir, rig_figure_jobs(run, spec))


def rig_figure_jobs(run, spec) -> list:
    """``[(file name, builder)]`` of the experiment's figures (paper Figs. 12, 13, 16, 17) and the
    differentiator's velocity."""
    key, cols, log, _m, _s, _e = run
    c = {cc: i for i, cc in enumerate(cols)}
    t = log[:, c["t"]]
    off = spec.simulation.estimator_off_at
    jobs = []

    def mark(ax):
        if off is not None:
            ax.axvline(off, color="gray", ls=":", lw=1.0)
            ax.annotate("estimator off", (off, 0.98), xycoords=("data", "axes fraction"), fontsize=8, color="gray",
                        ha="left", va="top")  # fmt: skip

    def one(fname, title, ylabel, curves, robust=False):
        def build():
            fig, ax = _axes(title, "time t [s]", ylabel)
            tail = []
            for name, style_, label in curves:
                ax.plot(*envelope(t, log[:, c[name]]), style_, lw=1.0, label=label)
                tail.append(log[len(log) // 20 :, c[name]])
            if robust:
                _robust_limits(ax, np.concatenate(tail))
            mark(ax)
            return _finish(fig, ax)

        jobs.append((fname, build))

    lab = style(key)[0]
    one("fig12_x.png", RIG_FIGURES[0][1], "x [m]", [("xd", "k--", "x_d"), ("x", "b-", f"x ({lab})")])
    one("fig13_e1.png", RIG_FIGURES[1][1], "e1 [m]", [("e1", "b-", "e1")])
    one("fig16_u_volts.png", RIG_FIGURES[2][1], "valve command [V]", [("u_plant", "b-", "valve volts")], robust=True)
    one("fig17_w_hat.png", RIG_FIGURES[3][1], "w, w_hat [m/s^2]", [("w", "k--", "lumped w of (28)"),
                                                                  ("w_hat", "b-", "w_hat")], robust=True)  # fmt: skip
    if "y_hat" in c:
        one("fig_velocity.png", RIG_FIGURES[4][1], "velocity [m/s]", [("y_hat", "c-", "y_hat (differentiator)"),
                                                                    ("y", "b-", "true y")], robust=True)  # fmt: skip
    return jobs
