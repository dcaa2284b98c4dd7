"""Figures of ``designer analyze`` (matplotlib figures without pyplot), written atomically.

=======================  ====================================================================
file                     what it shows
=======================  ====================================================================
bode_gf_e.png            Bode of Gf, of E = 1 - Gf (paper) and of the closed-loop w~/w, with
                         the disturbance frequencies and the bandwidth marked
tk_map.png               (T, k) map: estimation error at the disturbance frequencies against
                         the u_n transient peak, paper's E and closed loop; Pareto fronts, the
                         spec's design, unstable points
pole_zero.png            discrete pole-zero maps of the estimator (sigma -> u_n) and of Gf at Ts
                         by forward Euler, ZOH and Tustin (whole unit circle and near z = 1)
discretisation.png       continuous vs Euler/ZOH/Tustin frequency response of the estimator, and
                         the relative departure up to the Nyquist frequency
nyquist.png              Nyquist of the linearised loop (continuous; sampled with the
                         one-sample delay)
loop_bode.png            Bode of the loop with the margins; for p != q the phase margin along
                         the frozen sweep of the sliding motion
describing_function.png  harmonic balance: unstable quasi-linear roots vs e2 amplitude, the
                         predicted cycles and the simulated ones
=======================  ====================================================================
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ..util import strict_json
from ..util.figures import colormap, render_all, start_render, subplots
from ..util.files import write_files
from . import discrete
from .core import jsonable
from .margins import freqresp


def _db(x):
    return 20 * np.log10(np.maximum(np.abs(x), 1e-300))


def _omega(res, lo_factor=1e-2, hi_factor=1e2):
    ctx = res.context
    bw = res["bandwidth_rad_s"]
    lo = min(ctx["freqs"] + [bw]) * lo_factor
    hi = min(max(ctx["freqs"] + [bw]) * hi_factor, math.pi / res["design"]["Ts"])
    return np.logspace(math.log10(lo), math.log10(hi), 600)


def fig_bode_gf_e(res):
    ctx = res.context
    w = _omega(res)
    gf = freqresp(ct.ss(ctx["Gf"]), w)
    e = freqresp(ct.ss(ctx["E"]), w)
    ecl = freqresp(ctx["loop"].estimation_error(), w)
    fig, (a1, a2) = subplots(2, 1, figsize=(8, 6.5), sharex=True)
    a1.semilogx(w, _db(gf), label="Gf")
    a1.semilogx(w, _db(e), label="E = 1 - Gf (paper, (22)/(25))")
    a1.semilogx(w, _db(ecl), "--", label="w~/w, linearised closed loop")
    a2.semilogx(w, np.degrees(np.unwrap(np.angle(gf))), label="Gf")
    a2.semilogx(w, np.degrees(np.unwrap(np.angle(e))), label="E")
    a2.semilogx(w, np.degrees(np.unwrap(np.angle(ecl))), "--", label="w~/w loop")
    for item in res["estimation_error_gain"]:
        for ax in (a1, a2):
            ax.axvline(item["omega"], color="tab:red", lw=0.8, alpha=0.7)
        a1.annotate(f"w_d = {item['omega']:.3g}\n|E| = {item['gain']:.3g}", (item["omega"], _db(item["gain"])),
                    fontsize=8, color="tab:red", xytext=(4, -18), textcoords="offset points")  # fmt: skip
    bw = res["bandwidth_rad_s"]
    a1.axvline(bw, color="0.4", ls=":", lw=1)
    a1.axhline(-20 * math.log10(math.sqrt(2)), color="0.6", ls=":", lw=0.8)
    a1.annotate(f"bandwidth {bw:.3g} rad/s", (bw, -3), fontsize=8, xytext=(4, 4), textcoords="offset points")
    a1.set_ylabel("magnitude, dB")
    a2.set_ylabel("phase, deg")
    a2.set_xlabel("w, rad/s")
    a1.legend(fontsize=8, loc="lower left")
    a1.grid(True, which="both", alpha=0.3)
    a2.grid(True, which="both", alpha=0.3)
    a1.set_title(f"{res['name']}: estimator filter and estimation error")
    return fig


#: the panels of the (T, k) map: (error key, transient key, title, Pareto front key, which
#: points count as good): the paper's |E|, then the measured loop -- or, unmeasured, the
#: linearised closed loop
_TK_PAPER = ("error_paper", "un_peak", "linear: paper's |E(jw_d)| (assumes (10))", "pareto_paper",
             lambda p: p["stable"])  # fmt: skip
_TK_MEASURED = ("error_measured", "un_peak_measured", "measured: |w - w_hat|/A of the nonlinear sampled loop",
                "pareto_measured", lambda p: p["verdict"] == "converges")  # fmt: skip
_TK_LOOP = ("error_loop", "un_peak", "linearised closed loop |w~/w (jw_d)|", "pareto_loop", lambda p: p["stable"])


def fig_tk_map(res):
    """The (T, k) trade-off: linear (left: the paper's |E|) and measured (right: the nonlinear
    loop), each point at its u_n transient; measured cycling and diverging points are marked."""
    grid = res.get("tk_map")
    fig, axes = subplots(1, 2, figsize=(10, 6.2), sharey=False)
    if not grid:
        for ax in axes:
            ax.text(0.5, 0.5, "no (T, k) map in this result", ha="center", transform=ax.transAxes)
        return fig
    pts = grid["points"]
    measured = "verdict" in pts[0]
    ks = sorted({p["k"] for p in pts if p["k"] is not None})
    cmap = colormap("viridis")
    for ax, panel in zip(axes, (_TK_PAPER, _TK_MEASURED if measured else _TK_LOOP)):
        _tk_panel(ax, res, grid, panel, ks, cmap, measured)
    # one legend for both panels, below them: inside, it covered the front and the lines' ends
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.88, bottom=0.27, wspace=0.28)
    fig.suptitle(f"{res['name']}: (T, k) trade-off, T in [{grid['T'][0]:.3g}, {grid['T'][-1]:.3g}] s "
                 "(along each line T grows up and to the left: larger error, smaller transient)", fontsize=10)  # fmt: skip
    return fig


def _tk_panel(ax, res, grid, panel, ks, cmap, measured):
    """One panel of the (T, k) map: a line per k through its good points, the bad points at the
    edge, the Pareto front, the spec's design and the recommended one."""
    key, peak_key, title, front_key, good = panel
    pts = grid["points"]
    ok = [p for p in pts if good(p) and math.isfinite(p[peak_key]) and math.isfinite(p[key])]
    peaks = [p[peak_key] for p in ok]
    edge = (max(peaks) * 2.0) if peaks else 1.0
    _tk_lines(ax, ok, ks, cmap, key, peak_key)
    if measured and key == "error_measured":
        _tk_verdicts(ax, pts, key, peak_key, edge)
    else:
        _tk_unstable(ax, pts, edge)
    _tk_marks(ax, grid, pts, key, peak_key, front_key)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"u_n transient peak from sigma(0) = {res['sigma0']:.3g}")
    ax.set_ylabel("estimation error ratio")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)


def _tk_lines(ax, ok, ks, cmap, key, peak_key):
    """A line per k (one "T sweep" without k) through the good points ``ok``, in order of T."""
    for i, k in enumerate(ks or [None]):
        ps = sorted((p for p in ok if p["k"] == k), key=lambda p: p["T"])
        if not ps:
            continue
        ax.plot([p[peak_key] for p in ps], [p[key] for p in ps], "o-", ms=3, lw=0.8,
                color=cmap(i / max(len(ks) - 1, 1)), label=f"k = {k:.3g}" if k is not None else "T sweep")  # fmt: skip


def _tk_unstable(ax, pts, edge):
    """The points whose linearised loop is unstable, at the panel's ``edge``."""
    bad = [p for p in pts if not p["stable"]]
    if bad:
        ax.plot([edge] * len(bad), [max(p["error_paper"], 1e-12) for p in bad], "x", color="0.5",
                label=f"linearised unstable ({len(bad)}), at the edge")  # fmt: skip


def _tk_verdicts(ax, pts, key, peak_key, edge):
    """The measured points that cycle or diverge; a non-finite figure at the paper's error or the
    panel's ``edge``."""
    for verdict, marker, color in (("cycles", "s", "tab:purple"), ("diverges", "x", "tab:red")):
        bad = [p for p in pts if p["verdict"] == verdict]
        if bad:
            ys = [p[key] if math.isfinite(p[key]) else max(p["error_paper"], 1e-12) for p in bad]
            xs = [p[peak_key] if math.isfinite(p[peak_key]) else edge for p in bad]
            ax.plot(xs, ys, marker, color=color, mfc="none", ms=7, label=f"{verdict} ({len(bad)})")


def _tk_marks(ax, grid, pts, key, peak_key, front_key):
    """The Pareto front ``front_key``, the spec's design and (measured) the recommended design."""
    front = [pts[i] for i in grid.get(front_key, [])]
    if front:
        ax.plot([p[peak_key] for p in front], [p[key] for p in front], "-", color="tab:red", lw=2, alpha=0.6,
                label="Pareto front")  # fmt: skip
    d = grid["design"]
    if math.isfinite(d.get(peak_key, math.inf)) and math.isfinite(d.get(key, math.inf)):
        ax.plot([d[peak_key]], [d[key]], "*", ms=16, color="tab:orange", mec="k", label="spec's design")
    rec = grid.get("recommended")
    if rec and key == "error_measured":
        ax.plot([rec["un_peak_measured"]], [rec["error_measured"]], "D", ms=9, color="tab:green", mec="k",
                label=f"recommended T = {rec['T']:.3g}" + (f", k = {rec['k']:.3g}" if rec["k"] else ""))  # fmt: skip


def fig_pole_zero(res):
    ctx = res.context
    ts = res["design"]["Ts"]
    fig, axes = subplots(2, 2, figsize=(10, 9))
    marks = {"euler": ("tab:blue", "o"), "zoh": ("tab:green", "s"), "tustin": ("tab:red", "^")}
    th = np.linspace(0, 2 * math.pi, 400)
    for row, (name, sysc) in enumerate((("estimator sigma -> u_n", ctx["Hss"]), ("filter Gf", ctx["Fss"]))):
        ds = discrete.discretise(sysc, ts)
        pz = {k: discrete.pole_zero(v) for k, v in ds.items()}
        allp = np.array([complex(*p) for v in pz.values() for p in v["poles"]] or [1.0])
        span = max(float(np.max(np.abs(allp - 1.0))) * 1.3, 5 * ts)
        for col, zoom in enumerate((False, True)):
            ax = axes[row, col]
            ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8)
            for k, v in pz.items():
                c, mk = marks[k]
                P = np.array(v["poles"]).reshape(-1, 2)
                Z = np.array(v["zeros"]).reshape(-1, 2)
                ax.plot(P[:, 0], P[:, 1], mk, mfc="none", mec=c, ms=8, label=f"{k} poles")
                if len(Z):
                    ax.plot(Z[:, 0], Z[:, 1], mk, color=c, ms=4, alpha=0.8, label=f"{k} zeros")
            if zoom:
                ax.set_xlim(1 - span, 1 + span * 0.3)
                ax.set_ylim(-span * 0.65, span * 0.65)
                ax.set_title(f"{name}: near z = 1", fontsize=10)
            else:
                ax.set_xlim(-1.3, 1.3)
                ax.set_ylim(-1.3, 1.3)
                ax.set_title(f"{name}: unit circle, Ts = {ts:g} s", fontsize=10)
            ax.set_aspect("equal", adjustable="box")
            ax.grid(True, alpha=0.3)
        axes[row, 0].legend(fontsize=7, loc="lower left")
    return fig


def fig_discretisation(res):
    ctx = res.context
    ts = res["design"]["Ts"]
    sysc = ctx["Hss"]
    ds = discrete.discretise(sysc, ts)
    lo = min(ctx["freqs"] + [res["bandwidth_rad_s"]]) / 10
    w = np.logspace(math.log10(lo), math.log10(math.pi / ts * 0.999), 800)
    hc = freqresp(sysc, w)
    fig, (a1, a2, a3) = subplots(3, 1, figsize=(8, 8.5), sharex=True)
    a1.semilogx(w, _db(hc), "k", lw=2, label="continuous")
    a2.semilogx(w, np.degrees(np.angle(hc)), "k", lw=2, label="continuous")
    for k, sd in ds.items():
        hd = freqresp(sd, w)
        a1.semilogx(w, _db(hd), label=k)
        a2.semilogx(w, np.degrees(np.angle(hd)), label=k)
        a3.loglog(w, np.abs(hd - hc) / np.abs(hc), label=k)
    for ax in (a1, a2, a3):
        ax.axvline(res["bandwidth_rad_s"], color="0.4", ls=":", lw=1)
        for item in res["estimation_error_gain"]:
            ax.axvline(item["omega"], color="tab:red", lw=0.8, alpha=0.6)
        ax.grid(True, which="both", alpha=0.3)
    a1.set_ylabel("|u_n/sigma|, dB")
    a2.set_ylabel("phase, deg")
    a3.set_ylabel("relative departure")
    a3.set_xlabel("w, rad/s (up to pi/Ts)")
    a1.legend(fontsize=8)
    a1.set_title(f"{res['name']}: estimator discretised at Ts = {ts:g} s")
    return fig


def fig_nyquist(res):
    """Left: near -1 with the unit circle (python-control's Nyquist plot of the continuous loop and
    the sampled loop with the delay).  Right: the whole curve with the radius compressed,
    r -> log10(1 + r), so the low-frequency part of a loop with integrators stays visible."""
    L = res.context["loop"]
    fig, (ax, bx) = subplots(1, 2, figsize=(10, 5.8))
    try:
        resp = ct.nyquist_response([L.loop()], warn_nyquist=False, warn_encirclements=False)
        ct.nyquist_plot(resp, ax=ax, label="continuous")
    except Exception:  # noqa: BLE001 -- fall back to the plain response curve
        w = np.logspace(-3, 5, 2000)
        h = freqresp(L.loop(), w)
        ax.plot(h.real, h.imag, label="continuous")
    wd = np.logspace(-2, math.log10(math.pi / L.ts), 4000)
    hd = freqresp(L.loop_sampled(delay=True), wd)
    ax.plot(hd.real, hd.imag, "--", color="tab:red", lw=1, label="sampled at Ts, one-sample delay")
    th = np.linspace(0, 2 * math.pi, 300)
    ax.plot(np.cos(th), np.sin(th), ":", color="0.5", lw=0.8)
    ax.plot([-1], [0], "r+", ms=14)
    ax.set_xlim(-3, 2)
    ax.set_ylim(-3, 3)
    ax.set_aspect("equal", adjustable="box")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, alpha=0.3)
    wc = np.logspace(-3, math.log10(math.pi / L.ts), 4000)
    for h, style, label in ((freqresp(L.loop(), wc), "-", "continuous"), (hd, "--", "sampled + delay")):
        r = np.log10(1.0 + np.abs(h))
        z = r * np.exp(1j * np.angle(h))
        bx.plot(z.real, z.imag, style, label=label)
        bx.plot(z.real, -z.imag, style, color="0.7", lw=0.6)
    m1 = math.log10(2.0)
    bx.plot([-m1], [0], "r+", ms=14)
    bx.plot(m1 * np.cos(th), m1 * np.sin(th), ":", color="0.5", lw=0.8)
    bx.set_aspect("equal", adjustable="datalim")
    bx.set_title("whole curve, radius log10(1 + |L|) (mirror: negative frequencies)", fontsize=9)
    bx.legend(fontsize=8)
    bx.grid(True, alpha=0.3)
    lin = res["linearisation"]
    where = "p = q: exact" if lin["exact"] else f"frozen at e2* = {lin['e2']:.3g}"
    fig.suptitle(f"{res['name']}: Nyquist of the linearised loop ({where}); sampled with delay: PM "
                 f"{res['phase_margin_deg']:.3g} deg, GM {res['gain_margin']:.3g}", fontsize=10)  # fmt: skip
    return fig


def fig_loop_bode(res):
    L = res.context["loop"]
    lin = res["linearisation"]
    sweep = lin.get("frozen_sweep")
    rows = 3 if sweep else 2
    fig, axes = subplots(rows, 1, figsize=(8, 3 * rows + 0.5))
    mc = res["margins"]["continuous"]
    lo = 1e-2 * max(mc["crossover_rad_s"] or 1.0, 1e-3)
    w = np.logspace(math.log10(lo), math.log10(math.pi / L.ts), 1500)
    for sys, label, style in ((L.loop(), "continuous", "-"), (L.loop_sampled(delay=True), "sampled + delay", "--")):
        h = freqresp(sys, w)
        axes[0].semilogx(w, _db(h), style, label=label)
        ph = np.degrees(np.unwrap(np.angle(h)))
        ph -= 360.0 * math.ceil(ph[0] / 360.0)  # start in (-360, 0]: -180 is the critical line
        axes[1].semilogx(w, ph, style, label=label)
    axes[0].axhline(0, color="0.5", lw=0.8)
    axes[1].axhline(-180, color="0.5", lw=0.8)
    wc = res["crossover_rad_s"]
    if wc and math.isfinite(wc):
        for ax in axes[:2]:
            ax.axvline(wc, color="tab:red", lw=0.8)
    axes[0].set_title(f"{res['name']}: loop at the plant input; PM {res['phase_margin_deg']:.3g} deg, "
                      f"GM {res['gain_margin']:.3g} ({res['gain_margin_db']:.3g} dB), delay margin "
                      f"{res['delay_margin_s']:.3g} s", fontsize=9)  # fmt: skip
    axes[0].set_ylabel("|L|, dB")
    axes[1].set_ylabel("arg L, deg")
    axes[1].set_xlabel("w, rad/s")
    axes[0].legend(fontsize=8)
    for ax in axes[:2]:
        ax.grid(True, which="both", alpha=0.3)
    if sweep:
        ax = axes[2]
        e2 = [p["e2"] for p in sweep]
        pm = [p.get("phase_margin_deg", math.nan) if p["stable"] else math.nan for p in sweep]
        ax.semilogx(e2, pm, "o-", label="phase margin (stable points)")
        for p in sweep:
            if not p["stable"]:
                ax.axvline(p["e2"], color="tab:red", alpha=0.4, lw=6)
        ax.set_xlabel("e2* of the frozen linearisation on sigma = 0 (red: frozen loop unstable)")
        ax.set_ylabel("PM, deg")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def fig_describing(res):
    d = res.get("describing_function") or {}
    fig, ax = subplots(figsize=(8, 4.5))
    if not d.get("applicable"):
        ax.text(0.5, 0.5, d.get("reason", "no describing-function analysis"), ha="center", va="center",
                transform=ax.transAxes, wrap=True)  # fmt: skip
        ax.set_axis_off()
        return fig
    scan = d["scan"]
    ax.step(scan["e2_amplitude"], scan["unstable_roots"], where="post", color="k",
            label="unstable roots of the quasi-linear loop")  # fmt: skip
    ax.set_xscale("log")
    for c in d["cycles"]:
        ax.axvline(c["e2_amplitude"], color="tab:green" if c["stable"] else "tab:orange", lw=1.5,
                   label=f"{'stable' if c['stable'] else 'unstable'} cycle: e1 {c['e1_amplitude']:.3g} at "
                         f"{c['frequency_hz']:.3g} Hz")  # fmt: skip
    for cmp in d.get("comparison", []):
        sm = cmp["simulated"]
        if sm["kind"] == "limit cycle":
            ax.plot([sm["e2_amplitude"]], [0.5], "D", color="tab:blue", label=f"simulated: e1 {sm['e1_amplitude']:.3g} at "
                    f"{sm['frequency_hz']:.3g} Hz")  # fmt: skip
    # the scan spans many decades; show those around the cycles and the spec's error scale
    cs = res.context["model"].spec.check
    scale = max(max(abs(a), abs(b)) for a, b in cs.initial_errors)
    marks = [c["e2_amplitude"] for c in d["cycles"]] + [scale]
    ax.set_xlim(max(min(marks) * 1e-3, scan["e2_amplitude"][0]), min(max(marks) * 1e3, scan["e2_amplitude"][-1]))
    ax.set_xlabel("e2 amplitude B (e2 = B sin wt)")
    ax.set_ylabel("roots in the right half-plane")
    ax.set_title(f"{res['name']}: harmonic balance (describing functions of sig(e2)^r)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return fig


#: file -> caption (what to look for), for the report
CAPTIONS = {
    "bode_gf_e.png": "Gf and E = 1 - Gf of the linearised estimator with the disturbance frequencies marked: "
                     "|E| at those frequencies is the linear estimation error (the measured one is check (est)).",
    "tk_map.png": "The (T, k) trade-off: estimation error against the u_n transient peak; crosses are points where "
                  "the measured loop cycles or diverges -- a design on the front is only good where it converges.",
    "pole_zero.png": "Discrete poles and zeros of the estimator at Ts for forward Euler, ZOH and Tustin: every pole "
                     "must lie inside the unit circle.",
    "discretisation.png": "The estimator's frequency response continuous and discretised: where the curves part, "
                          "forward Euler at Ts no longer realises the filter.",
    "nyquist.png": "Nyquist plot of the loop linearised at one operating point (orientation, not a verdict): the "
                   "measured margins are check (m).",
    "loop_bode.png": "Bode plot of the linearised loop with its margins; for p != q the phase margin along the "
                     "frozen sweep of the sliding motion.",
    "describing_function.png": "Harmonic balance: the amplitudes at which a cycle is predicted, against the "
                               "cycles the simulation finds (check (df)).",
}

FIGURES = {
    "bode_gf_e.png": fig_bode_gf_e,
    "tk_map.png": fig_tk_map,
    "pole_zero.png": fig_pole_zero,
    "discretisation.png": fig_discretisation,
    "nyquist.png": fig_nyquist,
    "loop_bode.png": fig_loop_bode,
    "describing_function.png": fig_describing,
}


def render(result) -> dict:
    """``{file name: PNG bytes}`` of every figure of ``result`` (drawn in parallel)."""
    names = list(FIGURES)
    return dict(zip(names, render_all([(FIGURES[n], (result,)) for n in names])))


class PendingPlots:
    """The figures of an analysis being drawn in the background (:func:`start_plots`)."""

    def __init__(self, result, out_dir, json_name="analysis.json"):
        self.result, self.out_dir, self.json_name = result, out_dir, json_name
        self._names = list(FIGURES)
        self._rendering = start_render([(FIGURES[n], (result,)) for n in self._names])

    def write(self) -> list:
        """Wait for the figures and write them (with the JSON) as :func:`write_plots` does."""
        files = dict(zip(self._names, self._rendering.result()))
        self.result["plots"] = sorted(files)
        if self.json_name:
            text = strict_json.dumps(jsonable(self.result, keep_nonfinite=True)) + "\n"
            files[self.json_name] = text.encode("utf-8")
        out = write_files(files, self.out_dir, last=self.json_name)
        return [out / name for name in sorted(files)]


def start_plots(result, out_dir, json_name="analysis.json") -> PendingPlots:
    """Start drawing the figures of ``result`` in forked processes; :meth:`PendingPlots.write`
    writes them into ``out_dir`` when they are done (the caller works meanwhile)."""
    return PendingPlots(result, out_dir, json_name)


def write_plots(result, out_dir, json_name="analysis.json") -> list:
    """Render the figures (and ``json_name`` unless None) and move them into ``out_dir``.

    Files are staged in a temporary directory next to ``out_dir`` and moved into place, so a
    failure leaves nothing half-written; ``result["plots"]`` lists the figure names.
    """
    return start_plots(result, out_dir, json_name).write()
