"""Per-law performance metrics of a closed-loop run, computed at the full sample rate.

Definitions (also in the JSON's ``definitions`` and in docs/simulation.md, "Simulation"):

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
    [simulation].settling_band, else 2 % of |e1(0)| (or of max|x_d| when e1(0) = 0).
``max_abs_w_error``
    max_k |w[k] - w_hat[k]| for laws with an estimate; ``max_abs_w_error_steady`` the same over
    the second half of the run.
"""

from __future__ import annotations

import math

import numpy as np

DEFINITIONS = {
    "l2": "sqrt((1/T_f) * sum_k e1[k]^2 * Ts): the RMS of e1 over the run (the paper's l2 index with the sum "
    "as the Riemann sum of the integral)",
    "energy": "sum_k u[k]^2 * Ts (integral of u^2 dt)",
    "max_abs_u": "max_k |u[k]|",
    "tv_u_per_s": "sum_k |u[k+1] - u[k]| / T_f (total variation of u per second: chattering)",
    "settling_time": "first t after which |e1| stays within the settling band to the end (for at least the last 5 % "
    "of the run); null if never",
    "max_abs_w_error": "max_k |w[k] - w_hat[k]| over the run (laws with an estimate)",
    "max_abs_w_error_steady": "max_k |w[k] - w_hat[k]| over the second half of the run",
    "discretisation": "the plant as the loop integrates it ([simulation] plant_solver, plant_substeps N, u held over "
    "each sample) against the RK4 reference (max_abs_x_error), and its convergence: the relative change of the e1 RMS "
    "when the plant step is halved (2N substeps), replaying the log's own plant input to the plant alone "
    "(e1_rms_change_halving_replay: the solver's error) and in closed loop (e1_rms_change_halving_closed_loop), beside "
    "the change from the next noise seed (e1_rms_change_other_seed: the loop's sensitivity to any perturbation)",
}


def settling_band(spec, log_e1, log_xd) -> float:
    sim = spec.simulation
    if sim.settling_band is not None:
        return float(sim.settling_band)
    e0 = abs(float(log_e1[0]))
    if e0 > 0:
        return 0.02 * e0
    xd = float(np.max(np.abs(log_xd))) if len(log_xd) else 0.0
    return 0.02 * xd if xd > 0 else 1e-3


def compute(log, columns, ts, band, has_estimate):
    col = {c: i for i, c in enumerate(columns)}
    t, e1, u = log[:, col["t"]], log[:, col["e1"]], log[:, col["u"]]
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
    }
    outside = np.nonzero(~(np.abs(e1) <= band))[0]
    if len(outside) == 0:
        out["settling_time"] = 0.0
    elif outside[-1] + 1 <= int(0.95 * n):
        out["settling_time"] = float(t[outside[-1] + 1])
    if has_estimate:
        err = np.abs(log[:, col["w"]] - log[:, col["w_hat"]])
        out["max_abs_w_error"] = float(np.max(err))
        out["max_abs_w_error_steady"] = float(np.max(err[n // 2 :]))
    return out
