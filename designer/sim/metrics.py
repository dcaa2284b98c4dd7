"""Per-law performance metrics of a closed-loop run, computed at the full sample rate.

Definitions (also in the JSON's ``definitions`` and in docs/simulation.md, "Simulation").  e1 is
the plant's position error x - x_d (:func:`designer.engine.plant_error`), never the controller's
output e1, which a faulting step reports as 0:

``l2``
    the paper's l2(e1) = sqrt((1/T_f) * sum |e1|^2) with the sum taken as the Riemann sum of the
    integral, sum_k e1[k]^2 * Ts, over the whole run of length T_f: the RMS of e1.  (Summing
    samples without the factor Ts would make the index depend on the sample rate.)
``energy``
    integral of u^2 dt = sum_k u[k]^2 Ts (the paper's Fig. 9 at t = T_f).
``max_abs_u``
    max_k |u[k]|.
``tv_u_per_s``
    total variation of u per second, sum_k |u[k+1] - u[k]| / T_f: the chattering measure; a
    continuous control keeps it near the variation the reference needs, a switching one pays
    2*rho per sign change.
``settling_time``
    the first time after which |e1| stays inside ``settling_band`` until the end of the run,
    provided it stays there for at least the last 5 % of the run (null otherwise: a signal that
    merely passes through the band near the end has not settled); the band is
    [simulation].settling_band, else 2 % of |e1(0)| (or of max|x_d| when e1(0) = 0).  A run in
    which the controller faulted on any sample has not settled (null).
``fault_samples``
    the samples on which the controller faulted (computed no u: it held the last one).
``max_abs_w_error``
    max_k |w[k] - w_hat[k]| for laws with an estimate; ``max_abs_w_error_steady`` the same over
    the second half of the run.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine import plant_error
from ..spec.units import derived_units, grouped

__all__ = ["DEFINITIONS", "SPLIT_DEFINITIONS", "metric_units", "settling_band", "compute", "transient_end", "tracking_split", "sliding_l2"]

DEFINITIONS = {
    "l2": "sqrt((1/T_f) * sum_k e1[k]^2 * Ts): the RMS of e1 over the run (the paper's l2 index with the sum "
    "as the Riemann sum of the integral)",
    "energy": "sum_k u[k]^2 * Ts (integral of u^2 dt)",
    "max_abs_u": "max_k |u[k]|",
    "tv_u_per_s": "sum_k |u[k+1] - u[k]| / T_f (total variation of u per second: chattering)",
    "settling_time": "first t after which |e1| stays within the settling band to the end (for at least the last 5 % "
    "of the run); null if never, or if the controller faulted on any sample",
    "fault_samples": "samples on which the controller faulted (it computed no u there and held the last one)",
    "e1": "the plant's position error x - x_d (the true position in the controller's frame), not the controller's "
    "output",
    "max_abs_w_error": "max_k |w[k] - w_hat[k]| over the run (laws with an estimate)",
    "max_abs_w_error_steady": "max_k |w[k] - w_hat[k]| over the second half of the run",
    "discretisation": "the plant as the loop integrates it ([simulation] plant_solver, plant_substeps N, u held over "
    "each sample) against the RK4 reference (max_abs_x_error), and its convergence: the relative change of the e1 RMS "
    "when the plant step is halved (2N substeps), replaying the log's own plant input to the plant alone "
    "(e1_rms_change_halving_replay: the solver's error) and in closed loop (e1_rms_change_halving_closed_loop), beside "
    "the change from the next noise seed (e1_rms_change_other_seed: the loop's sensitivity to any perturbation)",
}


def settling_band(spec, log_e1, log_xd) -> float:
    """[simulation] settling_band, else 2 % of |e1(0)| (``log_e1``: the plant's x - x_d), else 2 %
    of max |x_d|, else 1e-3."""
    sim = spec.simulation
    if sim.settling_band is not None:
        return float(sim.settling_band)
    e0 = abs(float(log_e1[0]))
    if e0 > 0:
        return 0.02 * e0
    xd = float(np.max(np.abs(log_xd))) if len(log_xd) else 0.0
    return 0.02 * xd if xd > 0 else 1e-3


def compute(log, columns, ts, band, has_estimate):
    """The metrics of the module docstring of one run's ``log`` (columns named by ``columns``)."""
    col = {c: i for i, c in enumerate(columns)}
    t, u = log[:, col["t"]], log[:, col["u"]]
    e1 = plant_error(log, columns)
    faults = int(np.count_nonzero(log[:, col["fault"]]))
    n = len(t)
    tf = n * ts
    out = {
        "l2": math.sqrt(float(np.sum(e1 * e1)) * ts / tf),
        "energy": float(np.sum(u * u)) * ts,
        "max_abs_u": float(np.max(np.abs(u))),
        "tv_u_per_s": float(np.sum(np.abs(np.diff(u)))) / tf,
        "settling_time": None,
        "settling_band": band,
        "finite": bool(np.all(np.isfinite(log))),
        "samples": n,
        "fault_samples": faults,
    }
    outside = np.nonzero(~(np.abs(e1) <= band))[0]
    if faults:
        pass  # the controller stopped acting on some sample: the run has not settled
    elif len(outside) == 0:
        out["settling_time"] = 0.0
    elif outside[-1] + 1 <= int(0.95 * n):
        out["settling_time"] = float(t[outside[-1] + 1])
    if has_estimate:
        err = np.abs(log[:, col["w"]] - log[:, col["w_hat"]])
        out["max_abs_w_error"] = float(np.max(err))
        out["max_abs_w_error_steady"] = float(np.max(err[n // 2 :]))
    return out


#: the split of l2(e1) and the saturation share (tracking_split), for the JSON's definitions
def metric_units(units: dict) -> dict[str, str]:
    """Each metric's unit from ``[units]`` (:func:`designer.spec.units.derived_units`): the
    l2 indices are RMS values of e1, so in x's unit; energy in u^2 s; TV(u)/s in u/s; the estimate's
    error in w's (x/s^2); the times in s.  Empty without ``[units]``, and a metric whose unit would
    need an unstated one is left out (never a guessed unit)."""
    d = derived_units(units)
    x, u, w = d.get("x"), d.get("u"), d.get("w")
    squared = None if u is None else f"{grouped(u)}^2*s"
    table = {"l2": x, "l2_transient": x, "l2_steady": x, "l2_surface": x, "max_abs_e1_steady": x, "energy": squared,
             "max_abs_u": u, "tv_u_per_s": None if u is None else f"{grouped(u)}/s",
             "max_abs_w_error": w, "max_abs_w_error_steady": w, "settling_time": d.get("time"),
             "transient_end": d.get("time")}  # fmt: skip
    return {k: v for k, v in table.items() if v}


SPLIT_DEFINITIONS = {
    "l2_transient": "sqrt((1/T_f) * sum_{t < transient_end} e1^2 Ts): the part of l2(e1) before transient_end "
    "(l2^2 = l2_transient^2 + l2_steady^2)",
    "l2_steady": "sqrt((1/T_f) * sum_{t >= transient_end} e1^2 Ts): the part of l2(e1) after transient_end",
    "transient_end": "[tune] transient_end, else [simulation] settle_time, at most half the run (s)",
    "max_abs_e1_steady": "max |e1| for t >= transient_end",
    "saturated_fraction": "the share of the samples at which the actuator limits u (u != u_raw)",
    "saturated": "the actuator limited u on some sample (saturated_fraction > 0)",
    "gains": "the law's gains as its [controller] table writes them",
    "l2_surface": "ntsm_ude: l2(e1) of the ideal sliding motion on sigma = e1 + beta e2^(p/q) = 0 from e1(0), "
    "sqrt(beta^(q/p) |e1(0)|^(3 - q/p) / ((3 - q/p) T_f)): what the surface imposes whatever rho, T, k",
    "tuned": "simulate --tuned DIR: the laws run at the gains designer tune found (DIR/<law>.toml) and the protocol",
}


def transient_end(spec) -> float:
    """Where the transient part of l2(e1) ends: ``[tune] transient_end``, else ``[simulation]
    settle_time``, at most half the run (s)."""
    sim = spec.simulation
    stated = getattr(getattr(spec, "tune", None), "transient_end", None)
    return float(stated) if stated is not None else min(float(sim.settle_time), 0.5 * float(sim.duration))


def tracking_split(e1, ts: float, t_split: float, samples: int | None = None, u=None, u_raw=None) -> dict:
    """l2(e1) split at ``t_split`` (:data:`SPLIT_DEFINITIONS`), and the saturation share.

    ``samples``: the run's planned length when the log stopped early (a non-finite state or the
    abort bound): l2 is over the planned T_f, as for a run that ended."""
    e1 = np.asarray(e1, dtype=float)
    n = max(int(samples or len(e1)), 1)
    k = min(round(t_split / ts), len(e1))
    tf = n * ts
    head, tail = e1[:k], e1[k:]
    out = {
        "l2_transient": math.sqrt(float(np.sum(head * head)) * ts / tf),
        "l2_steady": math.sqrt(float(np.sum(tail * tail)) * ts / tf),
        "transient_end": float(t_split),
        "max_abs_e1_steady": float(np.max(np.abs(tail))) if len(tail) else math.inf,
        "saturated_fraction": 0.0,
    }
    if u is not None and u_raw is not None and len(u):
        out["saturated_fraction"] = float(np.count_nonzero(np.asarray(u) != np.asarray(u_raw))) / n
    return out


def sliding_l2(e10: float, p: int, q: int, beta: float, tf: float) -> float:
    """l2(e1) over ``tf`` of the ideal sliding motion on sigma = e1 + beta e2^(p/q) = 0 from e1(0)
    = ``e10``: e1' = -(e1/beta)^(q/p) reaches 0 at t_s = beta^(q/p) |e10|^(1-q/p) / (1 - q/p), and
    the integral of e1^2 dt up to it is beta^(q/p) |e10|^(3-q/p) / (3 - q/p) (substitute dt =
    -beta^(q/p) e1^(-q/p) de1), so l2 = sqrt(beta^(q/p) |e10|^(3-q/p) / ((3 - q/p) tf)) -- what the
    surface alone imposes, whatever the law's other gains (docs/tuning.md).  For p = q the motion
    is exponential, e1 = e10 exp(-t/beta), and the formula (r = 1) still holds over an infinite
    horizon."""
    r = q / p
    return math.sqrt(beta**r * abs(e10) ** (3.0 - r) / ((3.0 - r) * tf))
