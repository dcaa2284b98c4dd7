"""Figures 1-10 of Section V, in the paper's colours, from the engine's logs.

Curves are drawn from min/max envelopes of bins of samples (as an oscilloscope does), not from
every n-th sample: decimating a signal that chatters at the sample rate would alias it into a
smooth curve and hide exactly what the comparison is about.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..laws import style
from ..spec.units import derived_units
from ..util.figures import start_render, subplots

#: points of an envelope: min and max of ~900 bins, more than the plot area has pixel columns
MAX_POINTS = 1800

#: (file, title, caption: what to look for) of Figures 1-10 and the per-law small multiples
FIGURES = (
    ("fig01_x.png", "Position x (simulation)",
     "Position against the reference (dashed): every law should lie on it after the transient."),
    ("fig02_y.png", "Velocity y (simulation)",
     "Velocity against the reference's derivative: a band around a curve is chattering at the sample rate."),
    ("fig03_phase.png", "Phase portrait e1 vs e2 (simulation)",
     "The errors from the initial state towards the origin; the grey curve is the proposed law's surface "
     "sigma = 0. The paper's proof (if w_hat = w) has the trajectory reach it in finite time and slide along it: "
     "the curves show whether this loop does (a closed orbit is a limit cycle)."),
    ("fig04_e1.png", "Position error e1 (simulation)",
     "Tracking error: how fast it settles and how small it stays under the disturbance."),
    ("fig05_e2.png", "Velocity error e2 (simulation)",
     "Velocity error; the y axis is zoomed on the steady range where a note says so."),
    ("fig06_u.png", "Control signal u (simulation)",
     "Control effort of every law on one axis: a wide band is chattering (the small multiples below show "
     "each law on its own)."),
    ("fig07_sigma.png", "Sliding variable sigma (simulation)",
     "Sliding variable of the laws that have one: it should reach 0 and stay near it."),
    ("fig08_w_hat.png", "Estimated perturbation w_hat against w (simulation)",
     "The estimator's w_hat against the true lumped disturbance w (dashed): the gap is the estimation "
     "error that check (est) measures."),
    ("fig09_energy.png", "Energy integral of u^2 dt (simulation)",
     "Accumulated control energy: a steeper curve costs more actuator effort."),
    ("fig10_l2.png", "Performance index l2(e1) (simulation)",
     "The paper's l2 index of e1 per law (lower is better), as in Section V."),
    ("fig06b_u_per_law.png", "Control signal u, one panel per law (simulation)",
     "Each law's control signal on its own axis, so that no law's chattering hides another's."),
    ("fig08b_w_hat_per_law.png", "w_hat against w, one panel per law with an estimator (simulation)",
     "Each estimator's w_hat against w (dashed) on its own axis."),
)
#: file name -> caption, for the report
CAPTIONS = {f[0]: f[2] for f in FIGURES}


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
    fig, ax = subplots(figsize=(9.0, 3.8), dpi=110)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _robust_limits(ax, values):
    """Zoom the y axis on the range after the first 5 % of the run; say so when peaks are cut,
    with the range the drawn data span (not the axes' padded limits)."""
    values = values[np.isfinite(values)]
    if not len(values):
        return
    lo, hi = np.percentile(values, [0.2, 99.8])
    pad = 0.15 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
    full_lo, full_hi = ax.get_ylim()
    new_lo, new_hi = lo - pad, hi + pad
    if new_lo > full_lo or new_hi < full_hi:
        drawn = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()] or [values])
        drawn = drawn[np.isfinite(drawn)]
        data_lo, data_hi = (drawn.min(), drawn.max()) if len(drawn) else (lo, hi)
        ax.set_ylim(max(new_lo, full_lo), min(new_hi, full_hi))
        if data_lo < new_lo or data_hi > new_hi:  # the zoom cuts drawn data: say what it spans
            ax.annotate(f"y zoomed on the steady range; the curves span [{data_lo:.3g}, {data_hi:.3g}]",
                        (0.01, 0.02), xycoords="axes fraction", fontsize=7, color="gray")  # fmt: skip


def _finish(fig, ax, legend=True):
    """The legend outside the axes, right of them (it never covers a curve), and a tight layout."""
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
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


def write_figures(runs, out_dir, units=None, surface=None) -> list[str]:
    """Figures 1-10 of ``runs`` (see :func:`figure_jobs`) into ``out_dir``; returns file names."""
    return _write(out_dir, figure_jobs(runs, units, surface))


def labels(units=None) -> dict:
    """Axis labels of x, y, w, u and time from ``[units]`` (name -> unit string); a quantity
    without a unit is labelled by its name alone, never with a unit it may not have."""
    derived = derived_units(dict(units or {}))
    x, u, time = derived.get("x"), derived.get("u"), derived.get("time", "s")
    y, w = derived.get("y"), derived.get("w")

    def lab(name, unit):
        return f"{name} [{unit}]" if unit else name

    return {"x": lab("x", x), "y": lab("y", y), "e1": lab("e1", x), "e2": lab("e2", y), "u": lab("u", u),
            "w": lab("w, w_hat", w), "t": lab("time t", time), "l2": lab("l2(e1)", x),
            "energy": lab("integral of u^2 dt", f"{u}^2 {time}" if u else None)}  # fmt: skip


def figure_jobs(runs, units=None, surface=None) -> list:
    """``[(file name, builder)]`` of Figures 1-10 and the per-law panels of u and w_hat; runs:
    list of (key, columns, log, metrics, has_sigma, has_estimate); ``units``: the spec's
    ``[units]``; ``surface``: sigma(e1, e2) of the first run's law (drawn as sigma = 0 in the phase
    portrait), or None."""
    lab_ = labels(units)
    first_cols, first_log = runs[0][1], runs[0][2]
    c0 = {c: i for i, c in enumerate(first_cols)}
    t0 = first_log[:, c0["t"]]
    jobs = []

    def series(name, ylabel, fname, title, ref_col=None, which=lambda r: True, robust=False):
        def build():
            fig, ax = _axes(title, lab_["t"], ylabel)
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
        fig, ax = _axes(FIGURES[2][1], lab_["e1"], lab_["e2"])
        for key, cols, log, _m, _s, _e in runs:
            c = {cc: i for i, cc in enumerate(cols)}
            lab, col, ls = style(key)
            step = max(1, len(log) // (4 * MAX_POINTS))
            ax.plot(log[::step, c["e1"]], log[::step, c["e2"]], color=col, ls=ls, lw=0.9, label=lab)
        if surface is not None:
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            e1, e2 = np.meshgrid(np.linspace(x0, x1, 241), np.linspace(y0, y1, 241))
            ax.contour(e1, e2, surface(e1, e2), levels=[0.0], colors="gray", linewidths=1.6, alpha=0.8)
            ax.plot([], [], color="gray", lw=1.6, label=f"sigma = 0 ({style(runs[0][0])[0]})")
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
        return _finish(fig, ax)

    def panels(name, fname, title, ylabel, which, ref_col=None):
        chosen = [r for r in runs if which((r[0], r[4], r[5]))]
        if len(chosen) < 2:
            return

        def build():
            fig, axes = subplots(len(chosen), 1, figsize=(7.5, 1.5 + 1.35 * len(chosen)), dpi=110, sharex=True,
                                 squeeze=False)  # fmt: skip
            for ax, (key, cols, log, _m, _s, _e) in zip(axes[:, 0], chosen):
                c = {cc: i for i, cc in enumerate(cols)}
                lab, col, ls = style(key)
                if ref_col is not None:
                    ax.plot(*envelope(log[:, c["t"]], log[:, c[ref_col]]), "k--", lw=1.0)
                ax.plot(*envelope(log[:, c["t"]], log[:, c[name]]), color=col, lw=0.9)
                _robust_limits(ax, log[len(log) // 20 :, c[name]])
                ax.set_ylabel(ylabel, fontsize=8)
                ax.set_title(lab, fontsize=9, loc="left")
                ax.grid(True, alpha=0.3)
            axes[0, 0].figure.suptitle(title, fontsize=10)
            axes[-1, 0].set_xlabel(lab_["t"])
            fig.tight_layout()
            return fig

        jobs.append((fname, build))

    def energy():
        fig, ax = _axes(FIGURES[8][1], lab_["t"], lab_["energy"])
        for key, cols, log, _m, _s, _e in runs:
            c = {cc: i for i, cc in enumerate(cols)}
            lab, col, ls = style(key)
            ts = log[1, c["t"]] - log[0, c["t"]] if len(log) > 1 else 1.0
            ax.plot(*envelope(log[:, c["t"]], np.cumsum(log[:, c["u"]] ** 2) * ts), color=col, ls=ls, lw=1.0, label=lab)
        return _finish(fig, ax)

    def l2():
        fig, ax = _axes(FIGURES[9][1], "", lab_["l2"])
        keys = [r[0] for r in runs]
        vals = [r[3]["l2"] for r in runs]
        bars = ax.bar(range(len(keys)), vals, color=[style(k)[1] for k in keys], edgecolor="black", lw=0.5)
        ax.set_xticks(range(len(keys)), [style(k)[0] for k in keys], rotation=20, ha="right", fontsize=8)
        for b, v in zip(bars, vals):
            ax.annotate(f"{v:.3g}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
        return _finish(fig, ax, legend=False)

    series("x", lab_["x"], "fig01_x.png", FIGURES[0][1], ref_col="xd")
    series("y", lab_["y"], "fig02_y.png", FIGURES[1][1], ref_col="xd_dot")
    jobs.append(("fig03_phase.png", phase))
    series("e1", lab_["e1"], "fig04_e1.png", FIGURES[3][1])
    series("e2", lab_["e2"], "fig05_e2.png", FIGURES[4][1], robust=True)
    series("u", lab_["u"], "fig06_u.png", FIGURES[5][1], robust=True)
    series("sigma", "sigma", "fig07_sigma.png", FIGURES[6][1], which=lambda r: r[1], robust=True)
    series("w_hat", lab_["w"], "fig08_w_hat.png", FIGURES[7][1], ref_col="w", which=lambda r: r[2],
           robust=True)  # fmt: skip
    jobs.append(("fig09_energy.png", energy))
    jobs.append(("fig10_l2.png", l2))
    panels("u", "fig06b_u_per_law.png", FIGURES[10][1], lab_["u"], which=lambda r: True)
    panels("w_hat", "fig08b_w_hat_per_law.png", FIGURES[11][1], lab_["w"], which=lambda r: r[2], ref_col="w")
    return jobs


RIG_FIGURES = (
    ("fig12_x.png", "Position x and reference x_d (simulated rig)",
     "The rig's position against the reference (paper Fig. 12); the dotted line marks where the estimator is "
     "switched off."),
    ("fig13_e1.png", "Position error e1 (simulated rig)",
     "Tracking error of the rig (paper Fig. 13): compare before and after the estimator is switched off."),
    ("fig16_u_volts.png", "Control signal: valve command in volts (simulated rig)",
     "The valve command the DAC receives (paper Fig. 16): saturation and chatter show here."),
    ("fig17_w_hat.png", "Estimated disturbance w_hat against the lumped w (simulated rig)",
     "The estimate against the lumped disturbance of (28) computed from the model (paper Fig. 17)."),
    ("fig_velocity.png", "True velocity and the differentiator's estimate (simulated rig)",
     "The velocity the controller sees (the differentiator's) against the true one: its error drives the "
     "valve's chatter."),
)
CAPTIONS.update({f[0]: f[2] for f in RIG_FIGURES})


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
