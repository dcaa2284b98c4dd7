"""The switch-off experiment of Figs. 12-13 explained, on the rig model (issue 16, item 3).

With ``plant_model = "pneumatic"`` and ``estimator_off_at``, :func:`explain` adds to the
simulation's metrics:

``fit``
    the estimator-off phase of the spec's own run (after ``settle_time``) fitted by least squares to
    ``e1 ~ c0 + a sin(w t) + b cos(w t)`` at the reference's frequency w (:func:`fit_sinusoid`:
    the DC offset c0, the sinusoid's amplitude sqrt(a^2 + b^2), the residual RMS, R^2), and the
    lumped disturbance the estimator sees -- the log's ``w`` column, acc - u in the controller's
    frame, since the design model is x'' = u + w -- fitted to ``w ~ c + a_y y + a_x x`` in each
    phase (:func:`fit_disturbance`).  Where the law's estimator-off control is linear once its
    powers of e2 are read as e2 (:func:`designer.analysis.transfer.estimator_off_feedback`:
    ``tau = -k_e1 e1 - k_e2 e2``; for the ntsm_ude law e2^(p/q) ~ e2^(2-p/q) ~ e2 gives
    ``k_e1 = rho``, ``k_e2 = q/p + rho``) the w fit is carried through that loop (:func:`predict`):
    ``e1'' + (k_e2 - a_y) e1' + (k_e1 - a_x) e1 = c + a_y xd' + a_x xd``, which gives the DC
    c/(k_e1 - a_x) and the sinusoid's amplitude, and the |a_y| the model would need for the
    paper's roughly constant offset.
``decomposition`` (``decompose=True``, what ``designer run`` asks for)
    a shortened switch-off experiment (:data:`SHORT`) on the full rig model, then with each model
    term switched off, each term alone (every other term off) and every term off: DC offset and
    sinusoid amplitude of each and the change against the full model.  The terms are the rig
    model's public ``TERMS`` (term -> the parameter overrides that switch it off) when
    :mod:`designer.plants.pneumatic` has it, else :func:`local_terms`.  The overrides go to the
    loop's run-time world parameters -- the path ``designer sweep`` takes for its [uncertainty]
    draws (:meth:`designer.spec.UncertaintySpec.world`) -- so no variant needs a new build.
``search``
    whether some set of the parameters the paper does not give, over a stated plausible range
    (:data:`SEARCH_AXES`, relative to the spec's values; the valve's null offset solved for the
    paper's DC), reproduces a roughly constant offset of the paper's size (:data:`MATCH`).

Everything runs in the compiled loop, two runs at a time (ctypes releases the GIL).  No number of
the model is written here: the table of terms and the ranges are read from the loop's parameters.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import sympy as sp

from ..analysis.transfer import estimator_off_feedback
from ..engine import PLANT_ERROR, plant_error
from ..model import law_model
from ..plants import pneumatic as _rig
from ..util.numbers import number

__all__ = ["study", "explain", "fit_sinusoid", "fit_disturbance", "predict", "reference_frequency", "local_terms", "terms",
           "decompose", "search", "format_switch_off", "over_budget", "PAPER_DC", "SHORT", "MATCH", "SEARCH_AXES",
           "MAX_RUN_PLANT_STEPS"]  # fmt: skip

#: the paper's estimator-off error, Figs. 12-13 / Section VI: "decreases to ... -0.0065 meters approximately"
PAPER_DC = -0.0065
#: the shortened experiment of the decomposition and the search (s): the estimator off at ``off_at``,
#: ``duration`` in all, ``settle`` left out after the switch, so that e1 is fitted over 17 s (0.54 of
#: the reference's period at 0.2 rad/s).  A bound on the cost (some 80 runs of 2.5e5 samples): where the
#: estimator-off phase is periodic within a few seconds the fit agrees with the 60 s experiment's to a
#: few per cent; where it still drifts (a piston held by friction and the spool's overlap, leaking
#: slowly) it does not -- the fits' ``drift`` says so.
SHORT = {"off_at": 4.0, "duration": 25.0, "settle": 4.0}
#: "a roughly constant offset of the paper's size": |DC| within dc_rel_tolerance of |PAPER_DC|, the
#: sinusoid's amplitude below max_amplitude_over_dc of |DC|, and the estimator-on phase tracking
#: (e1 RMS over its second half within the settling band)
MATCH = {"dc_rel_tolerance": 0.3, "max_amplitude_over_dc": 0.25}
#: the search's axes: world parameter -> factors of the spec's value (the paper gives none of these;
#: the ranges are assumptions, stated in the output).  io_valve_gain: volts per unit of u (the
#: board's scaling); f_coulomb: seal and guide friction; a_leak: the spool's leakage area.
SEARCH_AXES = {
    "io_valve_gain": (0.5, 1.0, 2.0),
    "f_coulomb": (0.25, 1.0, 3.0),
    "a_leak": (0.3, 1.0, 3.0),
}
#: factors of the valve gain run once more beyond the grid (at the other axes' spec values), to show
#: the trend past the plausible range (and, on the rig example, past the estimator-on loop's stability)
BEYOND_GAINS = (4.0,)
#: the valve's null offset v_centre - io_valve_centre searched (V) -- assumed: a few tenths of a volt
#: at most for a proportional valve whose null the board's 5 V is meant to hit
NULL_OFFSET_RANGE = (-0.3, 0.3)
#: first step of the secant on the null offset, V
NULL_OFFSET_STEP = 0.02
#: stage-A points whose null offset is solved for the paper's DC (the smallest amplitudes that track)
SOLVE_BEST = 2
#: the columns a run logs
COLUMNS = ("t", PLANT_ERROR, "x", "y", "w", "xd")  # e1: the plant's x - x_d, never the controller's
#: parallel runs (the machine's cores are shared: two, as designer simulate runs its loops)
WORKERS = 2
#: the most plant solver steps (samples x plant_substeps) of one run of the decomposition or the
#: search: about 80 runs of the shortened experiment are made, whatever the spec's own duration, so
#: their length in samples is bounded here (the rig example's: 2.5e5 samples x 2 substeps)
MAX_RUN_PLANT_STEPS = 1_000_000


def over_budget(spec, setup=SHORT) -> str | None:
    """Why the decomposition and the search are not run at the spec's Ts (None: they are)."""
    sim = spec.simulation
    steps = setup["duration"] / spec.sample_time * max(1, int(sim.plant_substeps))
    if steps <= MAX_RUN_PLANT_STEPS:
        return None
    return (f"not run: each of the shortened experiment's ~80 runs ({setup['duration']:g} s at Ts = "
            f"{spec.sample_time:g} s, {int(sim.plant_substeps)} plant substeps) would take {steps:.3g} plant steps, over "
            f"the bound of {MAX_RUN_PLANT_STEPS:.0e}")  # fmt: skip


# ---------------------------------------------------------------------------------------- fits
def fit_sinusoid(t, e, omega) -> dict:
    """Least squares ``e ~ c0 + a sin(omega t) + b cos(omega t)`` (DC alone for ``omega`` None or 0).

    Returns c0, a, b, amplitude = hypot(a, b), phase (e ~ c0 + amplitude sin(omega t + phase)),
    residual_rms, r2 (1 - SS_res / SS_tot about the mean), window [t0, t1], samples, periods (of the
    window), and drift: the change over the window of a linear trend fitted beside the same terms (a
    DC offset that is still moving; 0 for a steady one)."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    cols = [np.ones_like(t)]
    if omega:
        cols += [np.sin(omega * t), np.cos(omega * t)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, e, rcond=None)
    r = e - A @ coef
    ss_res, ss_tot = float(r @ r), float(np.sum((e - e.mean()) ** 2))
    a, b = (float(coef[1]), float(coef[2])) if omega else (0.0, 0.0)
    span = float(t[-1] - t[0])
    drift = 0.0
    if span > 0 and len(t) > A.shape[1] + 1:
        trend, *_ = np.linalg.lstsq(np.column_stack([A, (t - t[0]) / span - 0.5]), e, rcond=None)
        drift = float(trend[-1])
    return {
        "c0": float(coef[0]), "a": a, "b": b, "amplitude": math.hypot(a, b), "phase": math.atan2(b, a),
        "residual_rms": math.sqrt(ss_res / len(e)), "r2": _r2(ss_res, ss_tot),
        "omega": float(omega) if omega else None, "window": [float(t[0]), float(t[-1])], "samples": int(len(t)),
        "periods": float(omega * span / (2 * math.pi)) if omega else None, "drift": drift,
    }  # fmt: skip


def fit_disturbance(x, y, w) -> dict:
    """Least squares ``w ~ c + a_y y + a_x x``: c, a_y, a_x, r2, residual_rms."""
    x, y, w = (np.asarray(v, float) for v in (x, y, w))
    A = np.column_stack([np.ones_like(x), y, x])
    coef, *_ = np.linalg.lstsq(A, w, rcond=None)
    r = w - A @ coef
    ss_res, ss_tot = float(r @ r), float(np.sum((w - w.mean()) ** 2))
    return {"c": float(coef[0]), "a_y": float(coef[1]), "a_x": float(coef[2]), "r2": _r2(ss_res, ss_tot),
            "residual_rms": math.sqrt(ss_res / len(w))}  # fmt: skip


def _r2(ss_res, ss_tot):
    if ss_tot > 0:
        return 1.0 - ss_res / ss_tot
    return 1.0 if ss_res == 0 else 0.0


def predict(wfit, feedback, omega, amplitude, target_amplitude=None) -> dict | None:
    """The linearised estimator-off loop ``tau = -k_e1 e1 - k_e2 e2`` (``feedback = (k_e1, k_e2)``,
    :func:`designer.analysis.transfer.estimator_off_feedback`) under w = c + a_y y + a_x x (see
    the module docstring): DC, the sinusoid's amplitude for a reference of ``amplitude`` at
    ``omega``, and (``target_amplitude``) the largest |a_y| -- a_x, c kept -- for which it stays
    below that.  None without a feedback (a law whose estimator-off control is not linear so)."""
    if feedback is None:
        return None
    k_e1, k_e2 = (float(k) for k in feedback)
    c, a_y, a_x = wfit["c"], wfit["a_y"], wfit["a_x"]
    w = float(omega or 0.0)

    def amp(ay, ax=a_x):
        num = complex(ax, w * ay)
        den = complex(k_e1 - ax - w * w, w * (k_e2 - ay))
        return amplitude * abs(num) / abs(den) if den != 0 else math.inf

    out = {"dc": c / (k_e1 - a_x) if k_e1 != a_x else math.inf, "amplitude": amp(a_y), "feedback": [k_e1, k_e2],
           "linearisation": "powers of e2 read as e2 (e2^(p/q) ~ e2^(2-p/q) ~ e2), y ~ xd' + e2, x ~ xd + e1"}  # fmt: skip
    if target_amplitude is not None and w > 0:
        out["target_amplitude"] = target_amplitude
        out["amplitude_a_y_zero"] = amp(0.0)  # a_x alone, as fitted
        out["a_y_required"] = _required_a_y(amp, target_amplitude)
        out["a_y_required_a_x_zero"] = _required_a_y(lambda ay: amp(ay, 0.0), target_amplitude)
    return out


def _required_a_y(amp, target):
    """The largest s >= 0 with amp(-s) <= target (amp(-s) grows with s towards the reference's
    amplitude: the valve a pure flow source), by bisection; None when amp(0) > target already."""
    if amp(0.0) > target:
        return None
    lo, hi = 0.0, 1.0
    while amp(-hi) <= target and hi < 1e9:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amp(-mid) <= target else (lo, mid)
    return -lo


def reference_frequency(spec, xd=None, ts=None) -> float | None:
    """The reference's frequency, rad/s: the one frequency of its sin/cos terms (linear in t), else
    the peak of the spectrum of the samples ``xd`` (every ``ts`` s); None for a constant reference."""
    sim = spec.simulation
    freqs = set()
    for f in sim.reference.atoms(sp.sin, sp.cos):
        arg = sp.expand(f.args[0])
        if arg.free_symbols != {sim.t}:
            freqs = None
            break
        try:
            poly = sp.Poly(arg, sim.t)
        except sp.PolynomialError:
            freqs = None
            break
        if poly.degree() != 1:
            freqs = None
            break
        freqs.add(abs(float(poly.coeffs()[0])))
    if freqs is not None and len(freqs) == 1:
        return freqs.pop()
    return _spectral_peak(xd, ts)


def _spectral_peak(xd, ts):
    if xd is None or ts is None or len(xd) < 8 or np.ptp(xd) == 0:
        return None
    x = np.asarray(xd, float) - np.mean(xd)
    n = 8 * len(x)
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x)), n))
    k = int(np.argmax(spec[1:])) + 1
    return 2 * math.pi * k / (n * ts)


# ---------------------------------------------------------------------------------------- terms
def local_terms(defaults: Mapping, sample_time: float) -> dict:
    """The rig model's base terms -- those its ``TERMS`` (the terms issue 16 added) does not name --
    and the overrides that switch each off, from the loop's world parameters ``defaults``:
    ``{term: (doc, overrides)}``.  Where the model has the newer parameters, an override set takes
    them along so that the term is off as a whole (dry friction: the Coulomb level, the Stribeck
    peak and the LuGre bristles; the valve's dynamics: the second-order spool too).  A term whose
    parameter is not in ``defaults`` is left out."""
    d = defaults
    has = lambda *keys: all(k in d for k in keys)  # noqa: E731
    lugre = has("f_static", "sigma0")
    second = has("valve_freq")
    table = {
        "dry_friction": ("dry friction of seals and guide: f_coulomb = 0"
                         + (", f_static = 0, sigma0 = 0 (no Stribeck peak, no LuGre bristles)" if lugre else ""),
                         lambda: {"f_coulomb": 0.0, **({"f_static": 0.0, "sigma0": 0.0} if lugre else {})}),
        "viscous_friction": ("viscous friction: beta = 0", lambda: {"beta": 0.0}),
        "spool_leakage": ("spool leakage: a_leak at 1e-3 of its value", lambda: {"a_leak": 1e-3 * d["a_leak"]}),
        "valve_dynamics": ("the spool's dynamics: a first-order spool of one sample (tau_valve = Ts"
                           + (", valve_freq = 0)" if second else ")"),
                           lambda: {"tau_valve": float(sample_time), **({"valve_freq": 0.0} if second else {})}),
        "area_asymmetry": ("the single rod's area asymmetry: rod 0.1 mm, pa0 = pb0",
                           lambda: {"rod": 1e-4, "pa0": d["pb0"]}),
        "dead_volumes": ("dead volumes of the chambers and tubing: dead_a, dead_b at 0.1 of their values",
                         lambda: {"dead_a": 0.1 * d["dead_a"], "dead_b": 0.1 * d["dead_b"]}),
        "valve_null_offset": ("the valve's null offset: v_centre = io_valve_centre",
                              lambda: {"v_centre": d["io_valve_centre"]}),
    }  # fmt: skip
    out = {}
    for name, (doc, make) in table.items():
        try:
            out[name] = (doc, make())
        except KeyError:
            continue
    return out


def terms(loop) -> tuple[dict, str]:
    """``({term: (doc, overrides, source)}, description)``: the rig model's public ``TERMS`` (term ->
    the parameter overrides that switch it off; a value may also be a (doc, mapping) pair or an
    object with ``overrides``, an override a callable of the parameter values) followed by
    :func:`local_terms` for the model's base terms ``TERMS`` does not name."""
    values = dict(loop.world_defaults)
    out = {}
    table = getattr(_rig, "TERMS", None) or {}
    for name, entry in table.items():
        doc, over = _term_entry(name, entry)
        over = {k: float(v(values) if callable(v) else v) for k, v in over.items()}
        out[str(name)] = (doc, over, "TERMS")
    for name, (doc, over) in local_terms(values, loop.sample_time).items():
        if name not in out:
            out[name] = (doc, over, "local")
    where = "designer.plants.pneumatic.TERMS and " if table else ""
    return out, where + "the base terms of designer.studies.switch_off.local_terms"


def _term_entry(name, entry):
    if isinstance(entry, Mapping) and "overrides" in entry:
        return str(entry.get("doc", entry.get("description", name))), dict(entry["overrides"])
    if isinstance(entry, Mapping):
        return str(name), dict(entry)
    if isinstance(entry, (tuple, list)):
        doc = next((e for e in entry if isinstance(e, str)), str(name))
        over = next((e for e in entry if isinstance(e, Mapping)), {})
        return doc, dict(over)
    over = getattr(entry, "overrides", None)
    if over is not None:
        return str(getattr(entry, "doc", getattr(entry, "description", name))), dict(over)
    raise TypeError(f"TERMS[{name!r}]: not a mapping of parameter overrides")


# ---------------------------------------------------------------------------------------- runs
def _experiment(loop, world, omega, setup, band, feedback) -> dict:
    """One shortened switch-off run with the world overrides ``world``: the estimator-on phase's e1
    RMS (second half), the estimator-off phase's e1 and w fits."""
    n = loop.samples(setup["duration"])
    log = loop.run(n, cols=COLUMNS, world=world, ude_off_at=setup["off_at"])
    t, e1, x, y, w, xd = (log[:, i] for i in range(len(COLUMNS)))
    off, settle = setup["off_at"], setup["settle"]
    out = {"samples": int(len(log)), "diverged_at": None if len(log) == n else (float(t[-1]) if len(log) else 0.0)}
    on = (t >= 0.5 * off) & (t < off)
    with np.errstate(over="ignore"):  # a runaway's RMS is inf: reported so ("inf!"), with where it diverged
        r_on = float(np.sqrt(np.mean(e1[on] ** 2))) if on.any() else None
    out["e1_rms_with_estimator"] = r_on
    out["tracks_with_estimator"] = r_on is not None and math.isfinite(r_on) and r_on <= band
    no = (t >= off + settle) & np.isfinite(e1)
    out.update(dc=None, amplitude=None, residual_rms=None, r2=None, drift=None, fit=None, disturbance=None,
               max_abs_e1_without_estimator=None)
    if out["diverged_at"] is None and no.sum() >= 16:
        fit = fit_sinusoid(t[no], e1[no], omega)
        ref = fit_sinusoid(t[no], xd[no], omega)
        wf = fit_disturbance(x[no], y[no], w[no])
        out.update(dc=fit["c0"], amplitude=fit["amplitude"], residual_rms=fit["residual_rms"], r2=fit["r2"],
                   drift=fit["drift"], fit=fit, disturbance=wf,
                   max_abs_e1_without_estimator=float(np.max(np.abs(e1[no]))))  # fmt: skip
        out["predicted"] = predict(wf, feedback, omega, ref["amplitude"])
    return out


def _pool_map(fn, items):
    items = list(items)
    if len(items) <= 1:
        return [fn(i) for i in items]
    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        return list(pool.map(fn, items))


def _changes(v, full):
    for k in ("dc", "amplitude"):
        a, b = v.get(k), full.get(k)
        v[f"{k}_change"] = None if a is None or b is None else a - b


def _same(over, defaults):
    return all(math.isclose(float(v), float(defaults[k]), rel_tol=1e-12, abs_tol=0.0) for k, v in over.items())


def decompose(spec, loop, omega, setup=SHORT, band=None) -> dict:
    """The shortened switch-off experiment on the full model, each term off, each term alone and
    every term off (see the module docstring): ``full``, ``terms`` (one row per term, its ``off`` and
    ``alone`` runs when it is active), ``core``, ``runs``, ``seconds``."""
    t0 = time.perf_counter()
    band = _band(spec) if band is None else band
    table, source = terms(loop)
    active, rows = _term_rows(table, loop.world_defaults, set(loop.world_names))
    everything = {k: v for over in active.values() for k, v in over.items()}
    jobs = _decomposition_jobs(active, everything)
    feedback = estimator_off_feedback(loop.model)
    results = dict(zip((k for k, _ in jobs),
                       _pool_map(lambda job: _experiment(loop, job[1], omega, setup, band, feedback), jobs)))  # fmt: skip
    full = results["full"]
    for k, v in results.items():
        if k != "full":
            _changes(v, full)
    for row in rows:
        if row["status"] == "active":
            row["off"] = results[f"off:{row['term']}"]
            row["alone"] = results.get(f"alone:{row['term']}")
    core = results.get("core")
    if core is not None:
        core["overrides"] = everything
    return {"setup": dict(setup), "terms_source": source, "full": full, "terms": rows, "core": core,
            "runs": len(jobs), "seconds": time.perf_counter() - t0,
            "note": "'off': the full model with that term switched off; 'alone': every other term off (but those "
                    "sharing a parameter with it); 'core': every term off.  dc_change / amplitude_change: against the "
                    "full model of the same run."}  # fmt: skip


def _term_rows(table: dict, defaults, known: set) -> tuple[dict, list]:
    """``(active, rows)``: the overrides of each term that can be switched off in the loop, and one
    row per term with its status (``active``, ``inactive``: off already, ``skipped``: not the loop's)."""
    active, rows = {}, []
    for name, (doc, over, origin) in table.items():
        unknown = sorted(set(over) - known)
        row = {"term": name, "doc": doc, "overrides": over, "source": origin}
        if unknown:
            row.update(status="skipped", note=f"not a parameter of the loop: {', '.join(unknown)}")
        elif _same(over, defaults):
            row.update(status="inactive", note="its overrides equal the spec's values: the term is off already")
        else:
            row["status"] = "active"
            active[name] = over
        rows.append(row)
    return active, rows


def _decomposition_jobs(active: dict, everything: dict) -> list:
    """``[(name, overrides)]`` of the decomposition's runs: the full model, each term off, each alone, the core."""
    jobs = [("full", {})] + [(f"off:{n}", o) for n, o in active.items()]
    if len(active) > 1:
        # alone: every other term off, except those that share a parameter with it (dry friction and
        # the LuGre bristles: switching the Coulomb level off would leave the bristles without g(v))
        jobs += [(f"alone:{n}", {k: v for m, o in active.items() if m != n and not set(o) & set(active[n])
                                 for k, v in o.items()}) for n in active]  # fmt: skip
    if active:
        jobs.append(("core", everything))
    return jobs


def _band(spec):
    sb = spec.simulation.settling_band
    return float(sb) if sb is not None else 2e-3


def _matches(v, target=PAPER_DC):
    if v.get("dc") is None or not v.get("tracks_with_estimator"):
        return False
    dc, amp = v["dc"], v["amplitude"]
    return (abs(abs(dc) - abs(target)) <= MATCH["dc_rel_tolerance"] * abs(target)
            and math.copysign(1.0, dc) == math.copysign(1.0, target)
            and amp <= MATCH["max_amplitude_over_dc"] * abs(dc))  # fmt: skip


def search(spec, loop, omega, setup=SHORT, band=None, target=PAPER_DC) -> dict:
    """Stage A: the grid :data:`SEARCH_AXES` (factors of the spec's values) at the spec's valve null,
    plus :data:`BEYOND_GAINS`; stage B: for the :data:`SOLVE_BEST` grid points of smallest
    sinusoid that track with the estimator, the valve's null offset (v_centre - io_valve_centre,
    within :data:`NULL_OFFSET_RANGE`) solved by the secant method for e1's DC = ``target``."""
    t0 = time.perf_counter()
    band = _band(spec) if band is None else band
    d, known, feedback = loop.world_defaults, set(loop.world_names), estimator_off_feedback(loop.model)
    axes, points = _search_points(d, known)
    run = lambda world: _experiment(loop, world, omega, setup, band, feedback)
    grid = [dict(_brief(r), params=p) for p, r in zip(points, _pool_map(run, points))]
    can_solve = {"v_centre", "io_valve_centre"} <= known
    centre = d.get("io_valve_centre", 0.0)
    ranked = sorted((g for g in grid if g["tracks_with_estimator"] and g["amplitude"] is not None),
                    key=lambda g: g["amplitude"])  # fmt: skip
    runs = len(points)
    solved = []
    if can_solve:
        for tries in _pool_map(lambda g: _secant_null_offset(g, run, d, centre, target), ranked[:SOLVE_BEST]):
            solved += tries
            runs += len(tries)
    for g in grid:
        g["null_offset"] = d["v_centre"] - centre if "v_centre" in d else None
    candidates = [c for c in grid + solved if c["dc"] is not None and c["tracks_with_estimator"]]
    best = min(candidates, key=lambda c: _score(c, target)) if candidates else None
    smallest = min((c["amplitude"] for c in candidates), default=None)
    return {
        "target": {"dc": target, "max_amplitude": MATCH["max_amplitude_over_dc"] * abs(target),
                   "criterion": f"|DC| within {MATCH['dc_rel_tolerance']:.0%} of {abs(target):g} m with the paper's "
                                f"sign, sinusoid amplitude below {MATCH['max_amplitude_over_dc']:.0%} of |DC|, and the "
                                f"estimator-on phase tracking (e1 RMS over its second half <= {band:g} m)"},
        "axes": {k: list(v) for k, v in axes.items()},
        "ranges": _search_ranges(axes, d, can_solve),
        "assumptions": "io_valve_gain (the board's volts per unit of u), f_coulomb and a_leak over factors "
                       f"{', '.join(f'{k}: {list(SEARCH_AXES[k])}' for k in axes)} of the spec's values; the "
                       f"valve's null offset v_centre - io_valve_centre within {list(NULL_OFFSET_RANGE)} V, solved "
                       "for the paper's DC at the grid points of smallest sinusoid that track with the estimator; "
                       f"valve gains x{list(BEYOND_GAINS)} once more beyond the grid.  Everything else at the spec's "
                       "values.",
        "grid": grid,
        "solved": solved,
        "best": best,
        "best_score": _score(best, target) if best else None,
        "smallest_amplitude_tracking": smallest,
        "reproduced": any(_matches(c, target) for c in candidates),
        "runs": runs,
        "seconds": time.perf_counter() - t0,
    }  # fmt: skip


def _search_points(d, known: set) -> tuple[dict, list]:
    """``(axes, points)``: the stage-A axes the loop has (values, from the spec's ``d``) and their grid
    of world overrides, then the :data:`BEYOND_GAINS` points."""
    axes = {k: [f * d[k] for f in fs] for k, fs in SEARCH_AXES.items() if k in known}
    points = [{}]
    for k, vals in axes.items():
        points = [dict(p, **{k: v}) for p in points for v in vals]
    if "io_valve_gain" in known:
        points += [{"io_valve_gain": f * d["io_valve_gain"]} for f in BEYOND_GAINS]
    return axes, points


def _secant_null_offset(g, run, d, centre, target) -> list:
    """Secant on the null offset dv for dc(dv) = target, from dv = the spec's offset: the runs made
    from the grid point ``g``."""
    base = dict(g["params"])
    dv0 = d["v_centre"] - centre
    hist = [(dv0, g)]
    dv1 = dv0 + NULL_OFFSET_STEP
    for _ in range(3):
        r = dict(_brief(run(dict(base, v_centre=centre + dv1))), params=dict(base, v_centre=centre + dv1))
        r["null_offset"] = dv1
        hist.append((dv1, r))
        if r["dc"] is None or abs(r["dc"] - target) <= 0.05 * abs(target):
            break
        (xa, ra), (xb, rb) = hist[-2], hist[-1]
        if ra["dc"] is None or rb["dc"] is None or rb["dc"] == ra["dc"]:
            break
        nxt = xb + (target - rb["dc"]) * (xb - xa) / (rb["dc"] - ra["dc"])
        nxt = min(max(nxt, NULL_OFFSET_RANGE[0]), NULL_OFFSET_RANGE[1])
        if nxt == xb:
            break
        dv1 = nxt
    return [r for _, r in hist[1:]]


def _score(c, target) -> float:
    """The distance of a run's (DC, amplitude) from the paper's (target, 0), in units of |target|."""
    return math.hypot((c["dc"] - target) / abs(target), c["amplitude"] / abs(target))


def _search_ranges(axes: dict, d, can_solve: bool) -> dict:
    """The ranges the search covered: each axis, the valve gains beyond the grid, the null offset."""
    ranges = {k: [min(v), max(v)] for k, v in axes.items()}
    if "io_valve_gain" in axes:
        ranges["io_valve_gain_beyond"] = [f * d["io_valve_gain"] for f in BEYOND_GAINS]
    if can_solve:
        ranges["null_offset"] = list(NULL_OFFSET_RANGE)
    return ranges


def _brief(r):
    """A search row: the numbers without the fits' details."""
    keys = ("dc", "amplitude", "residual_rms", "r2", "drift", "e1_rms_with_estimator", "tracks_with_estimator",
            "diverged_at")
    out = {k: r.get(k) for k in keys}
    out["a_y"] = r["disturbance"]["a_y"] if r.get("disturbance") else None
    return out


# ---------------------------------------------------------------------------------------- the entry
def explain(spec, loop, columns, log, decompose_terms=True, setup=SHORT, search_params=None) -> dict | None:
    """The ``switch_off_decomposition`` document of a rig run (None unless ``plant_model =
    "pneumatic"`` with ``estimator_off_at``): the fits of the run's own log (``columns``, ``log``:
    what :meth:`designer.engine.Loop.run` returned for every column), and with
    ``decompose_terms`` the decomposition and (``search_params``, default ``decompose_terms``) the
    parameter search, both on the shortened experiment ``setup``."""
    sim = spec.simulation
    if sim is None or sim.plant_model != "pneumatic" or sim.estimator_off_at is None:
        return None
    col = {c: i for i, c in enumerate(columns)}
    t = log[:, col["t"]]
    omega = reference_frequency(spec, log[:, col["xd"]], spec.sample_time)
    off, settle = sim.estimator_off_at, sim.settle_time
    band = _band(spec)
    no, on = t >= off + settle, (t >= settle) & (t < off)
    doc = {"omega": omega, "paper_dc": PAPER_DC}
    if no.sum() >= 16:
        fit = fit_sinusoid(t[no], plant_error(log, columns)[no], omega)
        ref = fit_sinusoid(t[no], log[no, col["xd"]], omega)
        phases = {}
        for key, m in (("with_estimator", on), ("without_estimator", no)):
            if m.sum() >= 16:
                phases[key] = fit_disturbance(log[m, col["x"]], log[m, col["y"]], log[m, col["w"]])
        wf = phases.get("without_estimator")
        doc["fit"] = {
            "e1_without_estimator": fit,
            "reference_amplitude": ref["amplitude"],
            "amplitude_over_reference": fit["amplitude"] / ref["amplitude"] if ref["amplitude"] > 0 else None,
            "disturbance": phases,
            "predicted": predict(wf, estimator_off_feedback(law_model(spec)), omega, ref["amplitude"],
                                 MATCH["max_amplitude_over_dc"] * abs(PAPER_DC)) if wf else None,
        }  # fmt: skip
    else:
        doc["fit"] = None
    wanted = decompose_terms or bool(search_params)
    why = over_budget(spec, setup) if wanted else None
    if why is not None:
        doc["not_run"] = why
        return doc
    if decompose_terms:
        doc["decomposition"] = decompose(spec, loop, omega, setup, band)
    if decompose_terms if search_params is None else search_params:
        doc["search"] = search(spec, loop, omega, setup, band)
    return doc


# ---------------------------------------------------------------------------------------- text
def _g(v, fmt=".3g"):
    return number(v, fmt)


def _row(label, v):
    if v is None:
        return f"  {label:<34} (not run)"
    est = f"{_g(v.get('e1_rms_with_estimator'), '.2g')}{'' if v.get('tracks_with_estimator') else '!'}"
    if v.get("dc") is None:
        tail = f"diverged at {v['diverged_at']:.3g} s" if v.get("diverged_at") is not None else "no fit"
        return f"  {label:<34} {est:>9}  {tail}"
    return (f"  {label:<34} {est:>9} {v['dc']:>+9.4f} {v['amplitude']:>8.4f} {_g(v.get('dc_change'), '+.4f'):>9} "
            f"{_g(v.get('amplitude_change'), '+.4f'):>9} {v['r2']:>6.3f} {_g(v.get('drift'), '+.4f'):>8} "
            f"{_g((v.get('disturbance') or {}).get('a_y'), '.4g'):>9}")  # fmt: skip


def format_switch_off(doc) -> str:
    """The decomposition and the search as the report's text block."""
    lines = []
    fit = doc.get("fit")
    if fit:
        lines += _fit_lines(doc, fit)
    if doc.get("not_run"):
        lines += ["", f"decomposition and parameter search: {doc['not_run']}"]
    dec = doc.get("decomposition")
    if dec:
        lines += _decomposition_lines(dec)
    se = doc.get("search")
    if se:
        lines += _search_lines(se)
    return "\n".join(lines)


def _fit_lines(doc, fit) -> list[str]:
    """The text of the fits of the spec's own run: e1, the lumped w and the linearised loop's prediction."""
    lines = []
    f = fit["e1_without_estimator"]
    lines.append(f"spec's run, estimator off, {f['window'][0]:.4g}-{f['window'][1]:.4g} s ({f['periods']:.2g} "
                 f"periods of w = {_g(doc['omega'])} rad/s): e1 ~ {f['c0']:+.4g} + {f['amplitude']:.4g} sin(w t "
                 f"{f['phase']:+.3g}) m ({_g(fit.get('amplitude_over_reference'), '.0%')} of the reference's "
                 f"amplitude), residual RMS {f['residual_rms']:.2g} m, R^2 {f['r2']:.3f}, drift "
                 f"{f['drift']:+.2g} m "
                 f"(paper: about {doc['paper_dc']:g} m, roughly constant)")  # fmt: skip
    for key, wf in fit["disturbance"].items():
        lines.append(f"  lumped w {key.replace('_', ' ')}: w ~ {wf['c']:.4g} {wf['a_y']:+.4g} y {wf['a_x']:+.4g} x "
                     f"(R^2 {wf['r2']:.3f})")  # fmt: skip
    p = fit.get("predicted")
    if p:
        lines.append(f"  linearised loop with that w: DC {p['dc']:+.4g} m, sinusoid {p['amplitude']:.4g} m")
        if p.get("target_amplitude") is not None:
            req, req0 = p.get("a_y_required"), p.get("a_y_required_a_x_zero")
            with_ax = (f"|a_y| <= {abs(req):.3g} with a_x as fitted" if req is not None else
                       f"a_x below its fitted value (a_y = 0 alone leaves {p['amplitude_a_y_zero']:.2g} m)")
            lines.append(f"  a sinusoid below {p['target_amplitude']:.2g} m would need {with_ax}; |a_y| <= "
                         f"{_g(abs(req0) if req0 is not None else None, '.3g')} with a_x = 0")  # fmt: skip
    return lines


def _decomposition_lines(dec) -> list[str]:
    """The decomposition's table: the full model, each term off and alone, the core."""
    lines = []
    s = dec["setup"]
    lines.append("")
    lines.append(f"decomposition (terms: {dec['terms_source']}): estimator off at {s['off_at']:g} s of "
                 f"{s['duration']:g} s, e1 fitted from {s['off_at'] + s['settle']:g} s; {dec['runs']} runs in "
                 f"{dec['seconds']:.1f} s")  # fmt: skip
    lines.append(f"  {'variant':<34} {'est.RMS':>9} {'DC [m]':>9} {'sin [m]':>8} {'dDC':>9} {'dsin':>9} {'R^2':>6} "
                 f"{'drift':>8} {'a_y':>9}")  # fmt: skip
    lines.append(_row("full model", dec["full"]))
    for row in dec["terms"]:
        if row["status"] != "active":
            lines.append(f"  {row['term'] + ': ' + row['status']:<34} ({row['note']})")
            continue
        lines.append(_row(f"{row['term']} off", row["off"]))
        if row.get("alone") is not None:
            lines.append(_row(f"{row['term']} alone", row["alone"]))
    if dec.get("core") is not None:
        lines.append(_row("core (every term off)", dec["core"]))
    lines.append("  est.RMS: e1 RMS over the second half of the estimator-on phase ('!': the loop does not track "
                 "with the estimator); dDC, dsin: against the full model; drift: the change of a linear trend over "
                 "the window (the DC still moving); a_y: of w ~ c + a_y y + a_x x, 1/s")
    return lines


def _search_lines(se) -> list[str]:
    """The parameter search's text: its closest set, its smallest sinusoid, whether it reproduced the paper."""
    lines = []
    lines.append("")
    lines.append(f"parameter search ({se['runs']} runs in {se['seconds']:.1f} s): {se['assumptions']}")
    lines.append(f"  target: {se['target']['criterion']}")
    b = se["best"]
    if b:
        params = ", ".join(f"{k} = {v:.4g}" for k, v in b["params"].items()) or "the spec's values"
        lines.append(f"  closest set: {params} (null offset {_g(b.get('null_offset'), '+.3g')} V): DC "
                     f"{b['dc']:+.4f} m, sinusoid {b['amplitude']:.4f} m")  # fmt: skip
    lines.append(f"  smallest sinusoid of any set that tracks with the estimator: "
                 f"{_g(se['smallest_amplitude_tracking'], '.4f')} m (needed: < "
                 f"{se['target']['max_amplitude']:.2g} m)")  # fmt: skip
    lines.append(f"  reproduced: {'yes' if se['reproduced'] else 'no'}")
    beyond = [g for g in se["grid"] if set(g["params"]) == {"io_valve_gain"}]
    for g in beyond:
        lines.append(f"  beyond the grid, io_valve_gain = {g['params']['io_valve_gain']:.4g}: DC "
                     f"{_g(g['dc'], '+.4f')}, "
                     f"sinusoid {_g(g['amplitude'], '.4f')} m, tracks with the estimator: "
                     f"{'yes' if g['tracks_with_estimator'] else 'no'}")  # fmt: skip
    return lines


def study(decompose_terms: bool = False):
    """The switch-off decomposition as a study of :func:`designer.sim.simulate` (its ``studies``):
    ``{"switch_off_decomposition": explain(...)}`` on the rig's model, nothing elsewhere."""

    def run(spec, loop, columns, log):
        explained = explain(spec, loop, columns, log, decompose_terms=decompose_terms)
        return None if explained is None else {"switch_off_decomposition": explained}

    return run
