"""The sensing path designed, not assumed: the differentiator measured, its parameter chosen, the
trade-off measured in closed loop.

For a spec with a ``[differentiator]`` and a ``[simulation]``, :func:`sensing_analysis`:

1. **Open loop, four conditions.**  The generated controller runs open loop on the reference
   (:class:`designer.engine.SensingRun`: the loop's own C, the world's own sensing path): the
   true position is x_d(t), measured *clean* (no noise, no ADC), with the *noise* only (the
   spec's sensor noise, in metres), *quantised* only (the [io] sensor and ADC, no noise) and with
   *both* (the simulation's path).  Over the window [t0, end) it reports the relative RMS velocity
   error RMS(y_hat - x_d')/RMS(x_d') and the slope of y_hat on x_d' (1: unbiased), for the
   spec's differentiator, Levant's at the recommended L and the high-gain observer at the
   recommended eps.
2. **The parameter chosen by the tool.**  The noise level sigma (RMS, metres): the sensor's noise
   with the ADC's step q as uniform noise, sigma^2 = sigma_n^2 + q^2/12.  The acceleration bound
   A = max(max |x_d''| of the reference over the scenario, max |x''| of the true plant in the
   closed loop at the spec's differentiator over the whole trade-off run, its start included) --
   the differentiator differentiates the measured position, whose acceleration is the loop's, not
   only the reference's.
   Levant: the predicted error sqrt((lambda0 L Ts)^2 + lambda1^2 L sigma) (its orders in Ts and
   in the noise, constants 1; :func:`~designer.laws.differentiator.levant_error_bound`) grows with
   L, so its minimum subject to exactness with a margin, L >= MARGIN A, is L = MARGIN A.  The
   high-gain observer: eps minimising the worst-case lag alpha1 eps A/alpha2 plus the RMS noise
   sigma alpha2 sqrt(Ts/(2 alpha1 eps^3)) (closed form, :func:`recommended_eps`), kept at or
   above twice the smallest Euler-stable eps.  L from the reference alone (MARGIN max |x_d''|) is
   reported beside it.
3. **The trade-off.**  The closed loop (the spec's own world: plant, noise, ADC) over the first
   :data:`CURVE_SECONDS` s with the estimator on, for 8 values of L log-spaced around the
   recommended one (and the spec's), and 5 of eps: e1 RMS, TV(u) per second and the closed-loop
   velocity error over the window; a run whose e1 RMS exceeds the settling band has lost tracking.

The cost is bounded (:data:`CURVE_MAX_SAMPLES` per closed-loop run, :data:`OPEN_LOOP_MAX_SAMPLES`
per open-loop run); the runs are C, two at a time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter

from ..engine import PLANT_ERROR, Loop, SensingRun
from ..laws.base import GAIN_MIN
from ..laws.differentiator import high_gain_euler, levant_error_bound
from ..measured import Battery
from ..spec import DifferentiatorSpec, Spec
from ..spec.load import MAX_EPS_SAMPLES
from ..util.figures import png, subplots
from ..util.numbers import number

__all__ = ["sensing_analysis", "sensing_section", "noise_levels", "recommended_L", "recommended_eps", "CONDITIONS",
           "MARGIN", "FIGURE", "CAPTIONS"]  # fmt: skip

#: L >= MARGIN x the acceleration bound: Levant's exactness needs |x''| <= L; the bound is the
#: largest measured on one run, the margin covers what that run did not show
MARGIN = 2.0
#: the closed-loop runs of the trade-off: the first CURVE_SECONDS s (the estimator on) ...
CURVE_SECONDS = 30.0
#: ... and at most this many samples each
CURVE_MAX_SAMPLES = 300_000
#: the open-loop runs: the scenario's duration, at most this many samples
OPEN_LOOP_MAX_SAMPLES = 600_000
#: the trade-off's points: L_rec 2^k and eps_rec 2^k
LEVANT_STEPS = tuple(range(-3, 5))
HIGH_GAIN_STEPS = tuple(range(-2, 3))
#: the four open-loop conditions: (key, label, world knobs); "both" is the simulation's own path
CONDITIONS = (
    ("clean", "clean", {"noise": 0.0, "sensing": 0.0}),
    ("noise", "noise only", {"sensing": 0.0}),
    ("quantised", "quantisation only", {"noise": 0.0}),
    ("both", "noise and quantisation", {}),
)
#: the measured curve's quietest point: the lowest TV(u) among the runs within (1 + KNEE) of the lowest e1 RMS
KNEE = 0.1
FIGURE = "fig_sensing_tradeoff.png"
CAPTIONS = {
    FIGURE: "The closed loop over the differentiator's parameter (the spec's world, the estimator on): e1 RMS (blue, "
            "left) and TV(u) per second (red, right) over Levant's L and over the high-gain observer's eps; a cross "
            "marks a run that lost tracking (e1 RMS beyond the settling band). Dashed: the spec's value; green: the "
            "recommended one.",
}  # fmt: skip


def noise_levels(spec: Spec) -> dict:
    """The measured position's noise in metres: ``sensor`` (the RMS sensor noise), ``adc_step``
    (one ADC level, 0 without [io]) and ``effective``, sqrt(sensor^2 + adc_step^2/12)."""
    sim, io = spec.simulation, spec.io
    if io is not None:
        per_volt = io.stroke / (io.sensor_volts_max - io.sensor_volts_min)
        sensor = sim.sensor_noise * per_volt
        step = (io.adc_volts_max - io.adc_volts_min) / 2**io.adc_bits * per_volt
    else:
        sensor, step = sim.sensor_noise, 0.0
    return {"sensor": sensor, "adc_step": step, "effective": math.sqrt(sensor**2 + step**2 / 12.0)}


def recommended_L(accel: float, margin: float = MARGIN) -> float:
    """Levant's L: the minimiser of :func:`~designer.laws.differentiator.levant_error_bound` (which
    grows with L) subject to L >= margin x accel, i.e. margin x accel."""
    return margin * accel


def recommended_eps(accel: float, sigma: float, ts: float, alpha1: float = 2.0, alpha2: float = 1.0) -> float:
    """The high-gain observer's eps minimising alpha1 eps accel/alpha2 + sigma alpha2
    sqrt(Ts/(2 alpha1 eps^3)): eps = (1.5 sigma alpha2^2 sqrt(Ts/(2 alpha1))/(alpha1 accel))^(2/5),
    kept within [2 eps_min (Euler), MAX_EPS_SAMPLES Ts]."""
    _, eps_min = high_gain_euler(ts, 1.0, alpha1, alpha2)
    lo, hi = 2.0 * eps_min, MAX_EPS_SAMPLES * ts
    if sigma <= 0.0 or accel <= 0.0:
        return lo if sigma <= 0.0 else hi
    eps = (1.5 * sigma * alpha2**2 * math.sqrt(ts / (2.0 * alpha1)) / (alpha1 * accel)) ** 0.4
    return min(max(eps, lo), hi)


def _with_differentiator(spec: Spec, d: DifferentiatorSpec) -> Spec:
    return dataclasses.replace(spec, differentiator=d)


def _param(d: DifferentiatorSpec) -> tuple[str, float]:
    """(key, value) of the differentiator's tuned parameter: L or eps."""
    return ("L", d.L) if d.kind == "levant" else ("eps", d.eps)


def _params(kind: str, value: float) -> dict:
    return {"dif_L": value} if kind == "levant" else {"dif_eps": value}


def _window(spec: Spec, seconds: float) -> float:
    """The start of the metrics' window in a run of ``seconds``: the spec's settle time, at most
    half the run."""
    return min(spec.simulation.settle_time, seconds / 2.0)


def _open_loop(run: SensingRun, n: int, t0: float, params: dict, seed: int) -> dict:
    out = {}
    for key, _label, world in CONDITIONS:
        log = run.run(n, params=params, world=world, seed=seed)
        m = log[:, 0] >= t0
        v, yh = log[m, 2], log[m, 5]
        rv = float(np.sqrt(np.mean(v * v)))
        e = yh - v
        out[key] = {
            "relative_rms": float(np.sqrt(np.mean(e * e))) / rv if rv > 0 else math.inf,
            "slope": float(np.dot(yh, v) / np.dot(v, v)) if rv > 0 else math.nan,
            "max_abs_error": float(np.max(np.abs(e))) if len(e) else math.nan,
        }
    return out


def _closed(loop: Loop, n: int, t0: float, params: dict, band: float | None) -> dict:
    log = loop.run(n, cols=("t", PLANT_ERROR, "u", "y", "y_hat"), params=params)
    finite = len(log) == n and bool(np.all(np.isfinite(log)))
    t = log[:, 0]
    m = t >= t0
    e1, u, y, yh = log[m, 1], log[m, 2], log[m, 3], log[m, 4]
    span = max(float(m.sum()) * loop.sample_time, loop.sample_time)
    ry = float(np.sqrt(np.mean(y * y))) if len(y) else 0.0
    acc = np.abs(np.diff(log[:, 3])) / loop.sample_time
    row = {
        "e1_rms": float(np.sqrt(np.mean(e1 * e1))) if len(e1) else math.inf,
        "max_abs_e1": float(np.max(np.abs(e1))) if len(e1) else math.inf,
        "tv_u_per_s": float(np.sum(np.abs(np.diff(u)))) / span if len(u) > 1 else 0.0,
        "velocity_error_ratio": float(np.sqrt(np.mean((yh - y) ** 2))) / ry if ry > 0 else math.inf,
        # over the whole run, the start included: the differentiator must follow it too
        "max_abs_acceleration": float(np.max(acc)) if len(acc) else math.nan,
        "finite": finite,
    }
    row["tracking"] = finite and (band is None or row["e1_rms"] <= band)
    return row


def check_transients(spec: Spec) -> dict:
    """max |x''| of the loop in each of the ``[check] initial_errors`` runs (battery (a): the nominal
    plant, x_d = 0, w = 0, no noise, the spec's differentiator), over ``[check] duration``: the
    acceleration the differentiator must follow from a large initial error, which the scenario
    alone does not show.  A run that stops (diverges) has ``finite`` false."""
    battery = Battery(spec)
    loop = battery.loop
    n = battery.samples(spec.check.duration, "(a)")
    runs = []
    for e0 in spec.check.initial_errors:
        log = loop.run(n, cols=("y",), world=battery.initial_error_world(e0))
        acc = np.abs(np.diff(log[:, 0])) / loop.sample_time
        finite = len(log) == n and bool(np.all(np.isfinite(log)))
        runs.append({"initial_error": list(e0), "finite": finite,
                     "max_abs_acceleration": float(np.max(acc)) if finite and len(acc) else None})  # fmt: skip
    values = [r["max_abs_acceleration"] for r in runs if r["finite"]]
    return {"runs": runs, "max": max(values) if values else None, "all_finite": all(r["finite"] for r in runs)}


def sensing_analysis(spec: Spec, workers: int = 2) -> dict | None:
    """The analysis of the module docstring as a JSON-able document; None for a spec without a
    ``[differentiator]`` or a ``[simulation]``."""
    d, sim = spec.differentiator, spec.simulation
    if d is None or sim is None:
        return None
    wall0 = time.perf_counter()
    ts = spec.sample_time
    noise = noise_levels(spec)
    sigma = noise["effective"]
    own_kind, (own_key, own_value) = d.kind, _param(d)
    other_kind = "high_gain" if own_kind == "levant" else "levant"
    n_curve, t0_curve, n_open, t0_open = _run_lengths(spec)
    band = sim.settling_band
    seed = int(sim.seed)
    # the observer's gains: the spec's when it is one, else the defaults (double pole)
    a1, a2 = (d.alpha1, d.alpha2) if own_kind == "high_gain" else (2.0, 1.0)
    _, eps_min = high_gain_euler(ts, 1.0, a1, a2)

    # the other kind's loop at a placeholder parameter (every parameter is passed at run time)
    placeholder = (DifferentiatorSpec(L=1.0) if other_kind == "levant"
                   else DifferentiatorSpec(kind="high_gain", eps=2.0 * eps_min))  # fmt: skip
    with ThreadPoolExecutor(max_workers=workers) as pool:
        other_loop_f = pool.submit(lambda: Loop(_with_differentiator(spec, placeholder)))
        transients_f = pool.submit(check_transients, spec)
        own_loop = Loop(spec)
        own_run = _closed(own_loop, n_curve, t0_curve, {}, band)
        own_sensing_f = pool.submit(SensingRun, own_loop)
        other_loop = other_loop_f.result()
        other_sensing_f = pool.submit(SensingRun, other_loop)
        # the acceleration bound: the reference's over the scenario, the loop's over its whole run
        own_sensing = own_sensing_f.result()
        ref_log = own_sensing.run(n_open, world={"noise": 0.0, "sensing": 0.0}, seed=seed)
        accel_ref, accel_loop, accel = _acceleration_bound(ref_log, own_run)
        L_rec = recommended_L(accel)
        eps_rec = recommended_eps(accel, sigma, ts, a1, a2)
        loops = {own_kind: own_loop, other_kind: other_loop}
        sensing = {own_kind: own_sensing, other_kind: other_sensing_f.result()}
        points = _tradeoff_points(L_rec, eps_rec, own_kind, own_value, ts, a1, a2)
        jobs = [(kind, v) for kind in ("levant", "high_gain") for v in points[kind]
                if not (kind == own_kind and v == own_value)]  # fmt: skip
        futures = [pool.submit(_closed, loops[k], n_curve, t0_curve, _params(k, v), band) for k, v in jobs]
        # open loop, four conditions, while the closed loops run
        rows = [(own_kind, own_value, "the spec's"), ("levant", L_rec, "recommended"),
                ("high_gain", eps_rec, "recommended")]  # fmt: skip
        open_rows = _open_loop_rows(pool, sensing, rows, n_open, t0_open, seed)
        results = {(k, v): f.result() for (k, v), f in zip(jobs, futures)}
        transients = transients_f.result()
    results[(own_kind, own_value)] = own_run
    curve = _curve(points, results)
    best = _best_measured(curve)
    lam1, lam0 = (d.lambda1, d.lambda0) if own_kind == "levant" else (1.5, 1.1)
    vel_rms = float(np.sqrt(np.mean(ref_log[ref_log[:, 0] >= t0_open, 2] ** 2)))
    # Levant's constants of order one, fitted on the open-loop runs at one L (the spec's, or the
    # recommended one)
    fit = open_rows[0] if own_kind == "levant" else open_rows[1]
    levant = _levant_recommended(L_rec, accel_ref, transients, fit, noise, ts, lam1, lam0, vel_rms)
    doc = {
        "kind": own_kind,
        "spec_parameter": {own_key: own_value},
        "noise_m": noise,
        "acceleration": {"reference_max": accel_ref, "loop_max": accel_loop, "bound": accel, "margin": MARGIN,
                         "loop_measured_at": {own_key: own_value}, "check_transients": transients},
        "recommended": {
            "levant": levant,
            "high_gain": {"eps": eps_rec, "alpha1": a1, "alpha2": a2, "eps_min_euler": eps_min,
                          "eps_reference_only": recommended_eps(max(accel_ref, GAIN_MIN), sigma, ts, a1, a2)},
        },
        "open_loop": {"window": [t0_open, n_open * ts], "reference_velocity_rms": vel_rms, "seed": seed,
                      "conditions": {k: lab for k, lab, _ in CONDITIONS}, "rows": open_rows},
        "tradeoff": {"window": [t0_curve, n_curve * ts], "seed": seed, "settling_band": band, **curve},
        "best_measured": best,
        "seconds": time.perf_counter() - wall0,
    }
    return doc


def _run_lengths(spec: Spec) -> tuple[int, float, int, float]:
    """``(n_curve, t0_curve, n_open, t0_open)``: the samples and the window's start of the trade-off's
    closed-loop runs (the estimator on, at most :data:`CURVE_SECONDS`) and of the open-loop runs."""
    sim, ts = spec.simulation, spec.sample_time
    on = sim.estimator_off_at if sim.estimator_off_at is not None else sim.duration
    n_curve = max(2, min(int(round(min(on, CURVE_SECONDS) / ts)), CURVE_MAX_SAMPLES))
    t0_curve = _window(spec, n_curve * ts)
    n_open = max(2, min(int(round(sim.duration / ts)), OPEN_LOOP_MAX_SAMPLES))
    t0_open = _window(spec, n_open * ts)
    return n_curve, t0_curve, n_open, t0_open


def _acceleration_bound(ref_log, own_run: dict) -> tuple[float, float, float]:
    """``(reference max, loop max, A)``: max |x_d''| of the reference, max |x''| of the loop's run and
    the bound A of both (module docstring, step 2)."""
    accel_ref = float(np.max(np.abs(ref_log[:, 3])))
    accel_loop = own_run["max_abs_acceleration"] if math.isfinite(own_run["max_abs_acceleration"]) else 0.0
    return accel_ref, accel_loop, max(accel_ref, accel_loop, GAIN_MIN)  # GAIN_MIN: no acceleration measured at all


def _open_loop_rows(pool, sensing: dict, rows: list, n_open: int, t0_open: float, seed: int) -> list[dict]:
    """The open-loop runs (four conditions) of each ``(kind, value, what)`` of ``rows``, run on ``pool``."""
    opened = [pool.submit(_open_loop, sensing[kind], n_open, t0_open, _params(kind, value), seed)
              for kind, value, _ in rows]  # fmt: skip
    return [{"kind": kind, "parameter": "L" if kind == "levant" else "eps", "value": value, "what": what,
             "conditions": f.result()} for (kind, value, what), f in zip(rows, opened)]  # fmt: skip


def _curve(points: dict, results: dict) -> dict:
    """``{kind: [row]}``: the closed-loop run at each trade-off point, its parameter first."""
    return {kind: [{("L" if kind == "levant" else "eps"): v, **results[(kind, v)]} for v in points[kind]]
            for kind in ("levant", "high_gain")}  # fmt: skip


def _tradeoff_points(L_rec: float, eps_rec: float, own_kind: str, own_value: float, ts: float, a1: float,
                     a2: float) -> dict:
    """The trade-off's L and eps: L_rec 2^k and eps_rec 2^k and the spec's own value, the eps kept
    Euler-stable and within :data:`~designer.spec.load.MAX_EPS_SAMPLES` samples."""
    points = {
        "levant": sorted({L_rec * 2.0**k for k in LEVANT_STEPS} | ({own_value} if own_kind == "levant" else set())),
        "high_gain": sorted({eps_rec * 2.0**k for k in HIGH_GAIN_STEPS} | ({own_value} if own_kind == "high_gain"
                                                                          else set())),
    }  # fmt: skip
    points["high_gain"] = [e for e in points["high_gain"]
                           if high_gain_euler(ts, e, a1, a2)[0] < 1.0 and e <= MAX_EPS_SAMPLES * ts]  # fmt: skip
    return points


def _best_measured(curve: dict) -> dict:
    """Per kind, the tracking run of the lowest e1 RMS and the quietest within :data:`KNEE` of it."""
    best = {}
    for kind, key in (("levant", "L"), ("high_gain", "eps")):
        ok = [r for r in curve[kind] if r["tracking"]]
        if ok:
            b = min(ok, key=lambda r: r["e1_rms"])
            quiet = min((r for r in ok if r["e1_rms"] <= (1.0 + KNEE) * b["e1_rms"]), key=lambda r: r["tv_u_per_s"])
            best[kind] = {"lowest_e1": {key: b[key], "e1_rms": b["e1_rms"], "tv_u_per_s": b["tv_u_per_s"]},
                          "quietest_near_lowest_e1": {key: quiet[key], "e1_rms": quiet["e1_rms"],
                                                      "tv_u_per_s": quiet["tv_u_per_s"]}}  # fmt: skip
    return best


def _levant_recommended(L_rec: float, accel_ref: float, transients: dict, fit: dict, noise: dict, ts: float,
                        lam1: float, lam0: float, vel_rms: float) -> dict:
    """The recommended L with its predicted errors, and Levant's constants c_s, c_n fitted on the
    open-loop ``fit`` row: c_s from the clean run, c_n from the noise-only run (its excess over clean)."""
    sigma = noise["effective"]

    def levant_pred(L):
        return math.hypot(lam0 * L * ts, lam1 * math.sqrt(L * sigma))

    Lf, cond = fit["value"], fit["conditions"]
    clean, noisy = cond["clean"]["relative_rms"] * vel_rms, cond["noise"]["relative_rms"] * vel_rms
    c_s = clean / (lam0 * Lf * ts)
    c_n = (math.sqrt(max(noisy**2 - clean**2, 0.0)) / (lam1 * math.sqrt(Lf * noise["sensor"]))
           if noise["sensor"] > 0 else None)  # fmt: skip

    def fitted(L):
        if c_n is None or vel_rms <= 0:
            return None
        return math.hypot(c_s * lam0 * L * ts, c_n * lam1 * math.sqrt(L * sigma)) / vel_rms

    return {"L": L_rec, "L_reference_only": recommended_L(accel_ref),
            "L_check_transients": recommended_L(transients["max"]) if transients["max"] else None,
            "predicted_error_bound": levant_error_bound(L_rec, sigma, ts, lam1, lam0),
            "predicted_relative_rms": levant_pred(L_rec) / vel_rms if vel_rms > 0 else None,
            "predicted_relative_rms_reference_only": (levant_pred(recommended_L(accel_ref)) / vel_rms
                                                      if vel_rms > 0 else None),
            "fitted_constants": {"L": Lf, "c_s": c_s, "c_n": c_n},
            "fitted_relative_rms": fitted(L_rec), "fitted_relative_rms_at_fit": fitted(Lf)}


def _fmt(v, spec=".3g"):
    return number(v, spec, missing="—")


def figure(doc: dict):
    """The trade-off figure: e1 RMS and TV(u)/s over L (left) and over eps (right)."""
    fig, axes = subplots(1, 2, figsize=(11.0, 4.0), dpi=110)
    own = doc["kind"]
    for ax, kind, key, label in ((axes[0], "levant", "L", "Levant's L [m/s^2]"),
                                 (axes[1], "high_gain", "eps", "high-gain observer's eps [s]")):  # fmt: skip
        rows = doc["tradeoff"][kind]
        xs = np.array([r[key] for r in rows])
        e1 = np.array([r["e1_rms"] for r in rows])
        tv = np.array([r["tv_u_per_s"] for r in rows])
        ok = np.array([r["tracking"] for r in rows], dtype=bool)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.plot(xs, e1, "b-", lw=1.0, alpha=0.5)
        ax.plot(xs[ok], e1[ok], "bo", ms=5, label="e1 RMS")
        if (~ok).any():
            ax.plot(xs[~ok], e1[~ok], "bx", ms=7, label="e1 RMS, tracking lost")
        ax.xaxis.set_minor_formatter(NullFormatter())
        lo, hi = float(np.min(e1[np.isfinite(e1)])), float(np.max(e1[np.isfinite(e1)]))
        if hi < 10.0 * lo:  # at least a decade: a flat curve looks flat
            mid = math.sqrt(lo * hi)
            ax.set_ylim(mid / math.sqrt(10.0) / 1.2, mid * math.sqrt(10.0) * 1.2)
        ax.set_xlabel(label)
        ax.set_ylabel("e1 RMS [m]", color="b")
        ax.grid(True, which="both", alpha=0.3)
        tw = ax.twinx()
        tw.set_yscale("log")
        tw.plot(xs, tv, "r-", lw=1.0, alpha=0.5)
        tw.plot(xs, tv, "rs", ms=4, label="TV(u)/s")
        tw.set_ylabel("TV(u) per second", color="r")
        rec = doc["recommended"][kind][key]
        ax.axvline(rec, color="g", lw=1.2)
        ax.annotate("recommended", (rec, 0.98), xycoords=("data", "axes fraction"), fontsize=8, color="g",
                    ha="left", va="top")  # fmt: skip
        if kind == own:
            v = doc["spec_parameter"][key]
            ax.axvline(v, color="gray", ls="--", lw=1.0)
            ax.annotate("spec", (v, 0.90), xycoords=("data", "axes fraction"), fontsize=8, color="gray", ha="left",
                        va="top")  # fmt: skip
        hg = doc["recommended"]["high_gain"]
        ax.set_title("Levant's differentiator" if kind == "levant" else
                     f"high-gain observer (alpha1 = {hg['alpha1']:g}, alpha2 = {hg['alpha2']:g})")
        ax.annotate(f"closed loop [{doc['tradeoff']['window'][0]:g}, {doc['tradeoff']['window'][1]:g}) s, noise seed "
                    f"{doc['tradeoff']['seed']} for every run", (0.01, 0.02), xycoords="axes fraction", fontsize=7,
                    color="gray")  # fmt: skip
        handles = ax.get_legend_handles_labels()[0] + tw.get_legend_handles_labels()[0]
        ax.legend(handles=handles, fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def _title(kind):
    return "Levant" if kind == "levant" else "high-gain"


def _fit_text(doc: dict) -> str:
    lev = doc["recommended"]["levant"]
    fc = lev["fitted_constants"]
    if fc["c_n"] is None or lev["fitted_relative_rms"] is None:
        return ""
    measured = next(r for r in doc["open_loop"]["rows"] if r["kind"] == "levant" and r["what"] == "recommended")
    return (f"With the constants fitted on the open-loop runs at L = {fc['L']:.3g} (c_s = {fc['c_s']:.2g} on "
            f"lambda0 L Ts, c_n = {fc['c_n']:.2g} on lambda1 sqrt(L sigma)) the relative error at the recommended L is "
            f"predicted {lev['fitted_relative_rms']:.3g} and measured {measured['conditions']['both']['relative_rms']:.3g} "
            f"(noise and quantisation). ")  # fmt: skip


def _transients_text(doc: dict) -> str:
    """The [check] initial errors' acceleration: what L the scenario's recommendation leaves out."""
    tr = doc["acceleration"]["check_transients"]
    key, val = next(iter(doc["spec_parameter"].items()))
    if not tr["runs"]:
        return ""
    if tr["max"] is None or not tr["all_finite"]:
        bad = [r["initial_error"] for r in tr["runs"] if not r["finite"]]
        return (f"The [check] initial errors' runs at the spec's {key} = {val:g}: from {bad} the loop diverges "
                f"(see check l.sim); the scenario's recommendation does not cover them. ")  # fmt: skip
    return (f"The [check] initial errors' runs (battery (a), the nominal plant) need max |x''| = {tr['max']:.3g} "
            f"m/s^2 at the spec's {key} = {val:g}: L = {doc['recommended']['levant']['L_check_transients']:.3g} "
            f"with the margin -- the scenario's recommendation covers the scenario only, and a smaller L can lose "
            f"the loop from a large initial error (check l.sim judges the spec's). ")  # fmt: skip


def _best_text(doc: dict) -> str:
    parts = []
    for kind, key in (("levant", "L"), ("high_gain", "eps")):
        b = doc["best_measured"].get(kind)
        if b is None:
            parts.append(f"{_title(kind)}: no run kept tracking")
            continue
        lo, q = b["lowest_e1"], b["quietest_near_lowest_e1"]
        parts.append(f"{_title(kind)}: lowest e1 RMS {lo['e1_rms']:.3g} m at {key} = {lo[key]:.3g} (TV(u) "
                     f"{lo['tv_u_per_s']:.4g}/s), the lowest TV(u) within {100 * KNEE:g} % of it {q['tv_u_per_s']:.4g}/s "
                     f"at {key} = {q[key]:.3g}")  # fmt: skip
    return "Measured: " + "; ".join(parts) + ". "


def section(doc: dict, dir_name: str, figures=()) -> dict:
    """The report's section (title, text, tables, dir, figures) of an analysis document."""
    rec, acc, nz = doc["recommended"], doc["acceleration"], doc["noise_m"]
    own = doc["kind"]
    key, val = next(iter(doc["spec_parameter"].items()))
    ol = doc["open_loop"]
    text = (
        f"The spec's differentiator: {_title(own)}, {key} = {val:g}. Noise of the measured position: sensor "
        f"{nz['sensor']:.3g} m RMS, ADC step {nz['adc_step']:.3g} m, effective sigma = {nz['effective']:.3g} m. "
        f"Acceleration bound A = max(reference max |x_d''| = {acc['reference_max']:.3g}, closed-loop max |x''| = "
        f"{acc['loop_max']:.3g} at the spec's {key}) = {acc['bound']:.3g} m/s^2. Levant's predicted error "
        f"sqrt((lambda0 L Ts)^2 + lambda1^2 L sigma) grows with L, so the tool takes the smallest L with the margin: "
        f"L = {acc['margin']:g} A = {rec['levant']['L']:.3g} (from the reference alone it would be "
        f"{rec['levant']['L_reference_only']:.3g}). {_transients_text(doc)}{_fit_text(doc)}The high-gain observer's eps minimising lag alpha1 eps A/alpha2 plus "
        f"noise sigma alpha2 sqrt(Ts/(2 alpha1 eps^3)): eps = {rec['high_gain']['eps']:.3g} s (Euler-stable above "
        f"{rec['high_gain']['eps_min_euler']:.3g} s). Open loop: the generated controller on x_d(t) through the "
        f"simulation's own sensing path, window [{ol['window'][0]:g}, {ol['window'][1]:g}) s, relative RMS velocity "
        f"error RMS(y_hat - x_d')/RMS(x_d') and (in brackets) the slope of y_hat on x_d'. Closed loop: the spec's world "
        f"over [{doc['tradeoff']['window'][0]:g}, {doc['tradeoff']['window'][1]:g}) s with the estimator on, seed "
        f"{doc['tradeoff']['seed']} for every run (differences within the spread of another seed -- the simulation's "
        f"e1_rms_change_other_seed -- mean nothing). "
        f"{_best_text(doc)}"
        f"{doc['seconds']:.1f} s of analysis; the numbers are in {dir_name}/sensing.json."
    )  # fmt: skip
    labels = [lab for _, lab, _ in CONDITIONS]
    open_rows = []
    for r in ol["rows"]:
        cells = [f"{_title(r['kind'])} {r['parameter']} = {r['value']:.3g} ({r['what']})"]
        for k, _, _ in CONDITIONS:
            c = r["conditions"][k]
            cells.append(f"{_fmt(c['relative_rms'])} ({_fmt(c['slope'], '.2f')})")
        open_rows.append(cells)
    curve_rows = []
    for kind, k in (("levant", "L"), ("high_gain", "eps")):
        for r in doc["tradeoff"][kind]:
            mark = []
            if kind == own and r[k] == doc["spec_parameter"].get(k):
                mark.append("spec")
            if r[k] == rec[kind][k]:
                mark.append("recommended")
            curve_rows.append([f"{_title(kind)} {k} = {r[k]:.3g}" + (f" ({', '.join(mark)})" if mark else ""),
                               _fmt(r["e1_rms"]), _fmt(r["tv_u_per_s"], ".4g"), _fmt(r["velocity_error_ratio"]),
                               "yes" if r["tracking"] else "LOST"])  # fmt: skip
    return {
        "title": "Sensing path: the differentiator measured, its parameter chosen, the trade-off",
        "text": text,
        "tables": [
            {"caption": "Open loop on the reference: relative RMS velocity error (slope of y_hat on x_d')",
             "header": ["differentiator", *labels], "rows": open_rows},
            {"caption": "Closed loop over the differentiator's parameter",
             "header": ["differentiator", "e1 RMS [m]", "TV(u)/s", "RMS(y_hat - y)/RMS(y)", "tracking"],
             "rows": curve_rows},
        ],
        "dir": dir_name,
        "figures": list(figures),
    }


def sensing_section(spec: Spec, out_dir) -> tuple[dict, dict] | None:
    """Run :func:`sensing_analysis`, write ``sensing.json`` and the trade-off figure into
    ``out_dir``; ``(document, report section)``, or None for a spec without a [differentiator]
    (nothing is run or written)."""
    doc = sensing_analysis(spec)
    if doc is None:
        return None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / FIGURE).write_bytes(png(figure(doc)))
    (out / "sensing.json").write_text(json.dumps(_finite(doc), indent=2, default=_jsonable) + "\n")
    return doc, section(doc, out.name, [FIGURE])


def _finite(v):
    """``v`` with every non-finite float as None (JSON has no inf or NaN)."""
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(type(v).__name__)
