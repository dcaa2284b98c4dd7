"""The (T, k) map measured: every grid point's nonlinear verdict and measured trade-off.

Each point of :func:`designer.analysis.tk_map.sweep` is run on the battery's loop with its T
(and k) as run-time parameters -- one compiled library for the whole map, both cores:

* ``verdict``: battery (a) with the actuator limits -- ``converges`` (every run settles, or
  keeps a cycle the spec accepts), ``cycles`` (a sustained error above tolerance), or
  ``diverges`` (a run diverges or grows);
* ``error_measured``: the largest measured |w - w_hat|/A over the disturbance frequencies
  (battery (b));
* ``un_peak_measured``: the peak |u_n| from e(0) = (sigma0, 0), w = 0.

``pareto_measured`` is the front of the converging points in (error_measured,
un_peak_measured); ``recommended`` the point of that front with the smallest transient whose
measured error is no larger than the design's own (None when the design is on the front or
no point improves on it).
"""

from __future__ import annotations

import math

from .battery import worker_pool
from .classify import FAILED

__all__ = ["measure_point", "measure_map"]


def measure_point(battery, T, k, freqs, amps, sigma0) -> dict:
    """One grid point measured: its verdict, measured estimation error and u_n peak (module docstring)."""
    params = battery.model.law.estimator_filter(battery.spec.gains).params(T, k)
    runs = []
    for job in battery.initial_error_jobs(params=params):  # the first run that fails decides
        runs.append(job())
        if not battery.holds(runs[-1:]):
            break
    if any(r.kind in FAILED for r in runs):
        verdict = "diverges"
    elif battery.holds(runs):
        verdict = "converges"
    else:
        verdict = "cycles"
    out = {"verdict": verdict, "largest_amplitude": max(r.amplitude for r in runs)}
    if verdict == "diverges":
        return out | {"error_measured": math.inf, "un_peak_measured": math.inf}
    gains = [battery.sinusoid(w, a, params) for w, a in zip(freqs, amps)]
    err = max((g.get("measured_gain", math.inf) for g in gains), default=math.nan)
    un = battery.un_peak(sigma0, params)
    return out | {"error_measured": err, "un_peak_measured": un["peak"] if un else math.nan}


def _front(points, idx):
    cand = [(i, points[i]["error_measured"], points[i]["un_peak_measured"]) for i in idx]
    front = []
    for i, e, u in cand:
        if not (math.isfinite(e) and math.isfinite(u)):
            continue
        dominated = any((e2 <= e and u2 <= u) and (e2 < e or u2 < u) for j, e2, u2 in cand if j != i)
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i]["un_peak_measured"])


def measure_map(battery, grid: dict, freqs, amps, sigma0) -> dict:
    """Add the measured layer to ``grid`` (a :func:`~designer.analysis.tk_map.sweep` result), in
    place; returns it."""
    pts = grid["points"]
    d = grid["design"]
    with worker_pool() as pool:
        futs = [pool.submit(measure_point, battery, p["T"], p["k"], freqs, amps, sigma0) for p in pts]
        fd = pool.submit(measure_point, battery, d["T"], d["k"], freqs, amps, sigma0)
        for p, f in zip(pts, futs):
            p.update(f.result())
        d.update(fd.result())
    ok = [i for i, p in enumerate(pts) if p["verdict"] == "converges"]
    front = _front(pts, ok)
    grid["pareto_measured"] = front
    grid["n_cycling"] = sum(p["verdict"] == "cycles" for p in pts)
    grid["n_diverging"] = sum(p["verdict"] == "diverges" for p in pts)
    better = [i for i in front if pts[i]["error_measured"] <= d.get("error_measured", math.inf)
              and pts[i]["un_peak_measured"] < d.get("un_peak_measured", -math.inf)]  # fmt: skip
    grid["recommended"] = None
    if better and d.get("verdict") == "converges":
        best = min(better, key=lambda i: pts[i]["un_peak_measured"])
        grid["recommended"] = {"T": pts[best]["T"], "k": pts[best]["k"], "error_measured": pts[best]["error_measured"],
                               "un_peak_measured": pts[best]["un_peak_measured"]}  # fmt: skip
    return grid
