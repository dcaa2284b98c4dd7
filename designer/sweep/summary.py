"""A sweep's runs summed up per law and per grid point.

Definitions (also in the JSON's ``definitions`` and in docs/simulation.md, "Robustness at scale"):

``stable``
    the run went the whole scenario with every signal finite, the controller never raised its
    fault flag, and |e1| settled: it stays within the settling band of ``designer simulate``
    ([simulation] settling_band, else 2 % of |e1(0)|) at least over the last 5 % of the run;
``bounded``
    finite and fault-free, settled or not (a law that keeps a tracking error above the band is
    bounded but not stable);
``l2``, ``max_abs_u``, ``tv_u_per_s``, ``settling_time``
    as in ``designer simulate`` (sim/metrics.py), per run, computed in the C loop; their
    ``p50``, ``p95`` and ``max`` are over the runs where the value is finite (``settling_time``:
    over the runs that settled);
``worst``
    the run with the largest l2 (a run that did not stay finite, or faulted, ranks first), with
    its drawn parameters and grid point.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["stable", "bounded", "summarise", "DEFINITIONS", "METRICS"]

METRICS = ("l2", "max_abs_u", "tv_u_per_s", "settling_time")
DEFINITIONS = {
    "stable": "whole run finite, no controller fault, |e1| within the settling band over at least the last 5 % of "
    "the run (the band of designer simulate)",
    "bounded": "whole run finite and no controller fault",
    "l2": "sqrt((1/T_f) sum_k e1[k]^2 Ts) per run (designer simulate's l2)",
    "max_abs_u": "max_k |u[k]| per run",
    "tv_u_per_s": "sum_k |u[k+1] - u[k]| / T_f per run",
    "settling_time": "first t after which |e1| stays within the band (runs that settled)",
    "p50/p95/max": "over the runs where the value is finite",
    "worst": "the run of largest l2; a run that did not stay finite, or faulted, ranks first",
}


def bounded(row) -> bool:
    """Finite over the whole run and never faulted."""
    return bool(row["finite"]) and row["fault_samples"] == 0


def stable(row) -> bool:
    """Bounded and settled in the band."""
    return bounded(row) and row["settling_time"] is not None


def _stats(values) -> dict:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {"p50": None, "p95": None, "max": None, "n": 0}
    return {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "max": float(np.max(v)),
            "n": int(len(v))}  # fmt: skip


def summarise(rows, draws: list, points: list) -> dict:
    """The summary of ``rows`` (one law's, or one grid point's): ``draws[i]`` is draw i's
    ``{name: value}``, ``points[j]`` grid point j's ``{name: value}``."""
    n = len(rows)
    out = {
        "runs": n,
        "stable_fraction": sum(stable(r) for r in rows) / n if n else None,
        "bounded_fraction": sum(bounded(r) for r in rows) / n if n else None,
    }
    for m in METRICS:
        out[m] = _stats(r[m] for r in rows)
    if rows:
        def badness(r):  # a faulted run's outputs read 0 from its first fault: it ranks by being unbounded
            l2 = r["l2"] if r["l2"] is not None and math.isfinite(r["l2"]) else math.inf
            return (not bounded(r), l2)

        w = max(rows, key=badness)
        out["worst"] = {"run": w["index"], "draw": w["draw"], "params": draws[w["draw"]], "grid": points[w["point"]],
                        "l2": w["l2"], "stable": stable(w), "finite": bool(w["finite"])}  # fmt: skip
    return out
