"""Discretisation at Ts: forward-Euler step bounds, and Euler / ZOH / Tustin side by side.

The generated code steps the estimator with forward Euler (``z[k+1] = z[k] + Ts (A z[k] + B v[k])``),
so the Euler discretisation here is built from the model's own realisation exactly like that --
python-control's ``sample_system(..., method="euler")`` gives the same matrices (a test checks
it); ZOH and Tustin come from python-control for comparison.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ..symbolic.lti import euler_step_bound_numeric
from .margins import freqresp

METHODS = ("euler", "zoh", "tustin")


def euler(sys, ts) -> ct.StateSpace:
    """Forward Euler of a continuous state-space system, as the generated code steps it."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    return ct.ss(np.eye(A.shape[0]) + ts * A, ts * B, C, D, ts)


def discretise(sys, ts) -> dict:
    """``{"euler": ..., "zoh": ..., "tustin": ...}`` discrete versions of ``sys`` at ``ts``."""
    return {
        "euler": euler(sys, ts),
        "zoh": ct.sample_system(sys, ts, method="zoh"),
        "tustin": ct.sample_system(sys, ts, method="tustin"),
    }


def euler_max_ts(A) -> float:
    """Largest Ts with every eigenvalue of ``I + Ts A`` inside the unit circle (marginal ones at
    ``s = 0`` excepted): ``min -2 Re(lam)/|lam|^2`` (inf for a pure integrator)."""
    A = np.asarray(A, dtype=float)
    return euler_step_bound_numeric(np.linalg.eigvals(A)) if A.size else math.inf


def pole_zero(sysd) -> dict:
    """Poles and (transmission) zeros of a discrete SISO system, as ``[re, im]`` pairs."""
    poles = np.linalg.eigvals(np.asarray(sysd.A, dtype=float)) if np.asarray(sysd.A).size else []
    try:
        zeros = ct.zeros(sysd)
    except Exception:  # noqa: BLE001 -- a system without a computable zero set has none to show
        zeros = []
    return {"poles": [[float(np.real(p)), float(np.imag(p))] for p in poles],
            "zeros": [[float(np.real(z)), float(np.imag(z))] for z in zeros]}  # fmt: skip


def departure(sysc, sysd, omega) -> list:
    """How far the discrete response departs from the continuous one at each ``omega``.

    Relative error ``|Hd(exp(j w Ts)) - H(j w)| / |H(j w)|``, magnitude difference in dB and
    phase difference in degrees.
    """
    hc = freqresp(sysc, omega)
    hd = freqresp(sysd, omega)
    out = []
    for w, a, b in zip(np.atleast_1d(omega), hc, hd):
        out.append({
            "omega": float(w),
            "relative_error": float(abs(b - a) / abs(a)),
            "magnitude_db": float(20 * math.log10(abs(b) / abs(a))),
            "phase_deg": float(math.degrees(np.angle(b / a))),
        })  # fmt: skip
    return out


def max_departure(sysc, sysd, lo, hi, n=400) -> dict:
    """Largest relative departure over ``[lo, hi]`` rad/s (log grid) and where it occurs."""
    omega = np.logspace(math.log10(lo), math.log10(hi), n)
    hc = freqresp(sysc, omega)
    hd = freqresp(sysd, omega)
    rel = np.abs(hd - hc) / np.abs(hc)
    i = int(np.argmax(rel))
    return {"relative_error": float(rel[i]), "omega": float(omega[i]), "band": [float(lo), float(hi)]}


def first_unstable_ts(radius, ts_lo=1e-6, ts_hi=1.0, n=60) -> float:
    """Smallest Ts in ``[ts_lo, ts_hi]`` at which ``radius(Ts) >= 1`` (scan, then bisection).

    ``radius(Ts)`` is the spectral radius of a sampled loop.  A sampled loop's stability need not
    be monotone in Ts; this is the first loss of stability going up from small steps, which is
    the bound that matters when choosing Ts.  ``inf`` when stable on the whole range.
    """
    grid = np.logspace(math.log10(ts_lo), math.log10(ts_hi), n)
    prev = None
    for h in grid:
        if radius(h) >= 1.0:
            if prev is None:
                return float(h)
            lo, hi = prev, h
            for _ in range(40):  # to ~1e-9 relative
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if radius(mid) < 1.0 else (lo, mid)
            return float(hi)
        prev = h
    return math.inf
