"""Numerical check of the nominal closed loop (check (l), second part).

With the nominal compensation (2) exact, the error dynamics are the double integrator (4),
``e1' = e2``, ``e2' = tau + w``, whatever the plant.  This module closes that loop around the
law's own symbolic ``tau`` and states (estimator on, w = 0), discretises it with forward Euler at
the spec's Ts -- the rig's solver -- and simulates it from several initial errors with casadi
(an evaluation path independent of the printers).

Each run is classified from the envelope of |e1| over ten equal windows and the zero crossings
of e1 in the last window:

``converged``
    the last window's envelope is below ``tolerance * max(|e1(0)|, |e2(0)|)``;
``diverges``
    a non-finite value, or the envelope exceeds 1e6 times the initial error;
``growing``
    still above tolerance and the envelope grew by more than 10 % over the last window;
``limit cycle``
    an oscillation (at least one period in the last three windows) whose envelope changed by less
    than 10 % over the last window: sustained, reported with amplitude and frequency (a very
    lightly damped oscillation lands here too -- over the horizon of the check it does not die);
``stalled``
    no oscillation, and the envelope changed by less than 3 % over the last window: e1 stays
    away from zero;
``decaying``
    otherwise: above tolerance but shrinking, or creeping towards zero without oscillating
    (the sub-exponential convergence of a terminal surface near e2 = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from .casadi_bridge import to_casadi

N_WINDOWS = 10


@dataclass
class NominalRun:
    e0: tuple
    kind: str
    amplitude: float  # envelope of |e1| over the last window
    growth: float  # envelope(last window) / envelope(window before)
    frequency_hz: float  # of e1 over the last window (0 when not oscillating)
    e1: np.ndarray | None = None


def error_loop(model, w=0.0):
    """The nominal error loop as symbolic ``(X, Xdot)``: X = (e1, e2, law states).

    Regulation to a zero reference (x = e1, y = e2, x_d and its derivatives 0), estimator on,
    nominal plant = true plant, saturation inactive.  With the compensation (2) exact the error
    dynamics are then e1' = e2, e2' = tau + w for every law.
    """
    from .symbolic import Clamp

    e1, e2 = model.e1, model.e2
    keep = {e1, e2}
    sub = {model.sym("ude_enable"): 1, model.sym("x"): e1, model.sym("y"): e2,
           model.sym("xd"): 0, model.sym("xd_dot"): 0, model.sym("xd_ddot"): 0}  # fmt: skip

    def closed(expr):
        ex = model.expand(expr, keep=keep).replace(Clamp, lambda v, lo, hi: v)
        return sp.expand(ex.subs(sub))

    tau = closed(model.sym("tau"))
    rates = []
    for st in model.states:
        if st.rate is None:
            raise ValueError(f"state {st.name} is discrete; the nominal loop needs rates")
        rates.append(closed(st.rate))
    X = [e1, e2] + [st.symbol for st in model.states]
    Xdot = [e2, tau + w] + rates
    params = {p.symbol for p in model.params}
    allowed = set(X) | params
    for ex in Xdot:
        extra = ex.free_symbols - allowed
        if extra:
            raise ValueError(f"tau depends on {sorted(map(str, extra))}: the error loop is not closed")
    return X, Xdot


def euler_map(model, values=None):
    """casadi Function X[k] -> X[k+1] of the nominal error loop at the spec's parameter values."""
    X, Xdot = error_loop(model)
    values = values or model.param_values
    xs = ca.SX.sym("X", len(X))
    env = {s: xs[i] for i, s in enumerate(X)}
    env.update({sym: ca.DM(float(v)) for sym, v in values.items()})
    rhs = ca.vertcat(*[to_casadi(sp.sympify(ex), env) for ex in Xdot])
    ts = float(values[model.ts])
    return ca.Function("euler", [xs], [xs + ts * rhs]), ts


def simulate(model, initial_errors, duration, tolerance, keep_trajectory=False):
    """Simulate the nominal loop from each initial error; returns a list of :class:`NominalRun`."""
    step, ts = euler_map(model)
    n = int(round(duration / ts))
    n -= n % N_WINDOWS
    sim = step.mapaccum("sim", n)
    nstates = step.size1_in(0)
    runs = []
    for e0 in initial_errors:
        x0 = np.zeros(nstates)
        x0[0], x0[1] = e0
        traj = np.asarray(sim(x0)).reshape(nstates, n)
        e1 = traj[0]
        runs.append(classify(e1, ts, max(abs(e0[0]), abs(e0[1])), tolerance, tuple(e0)))
        if keep_trajectory:
            runs[-1].e1 = e1
    return runs


def classify(e1, ts, e0norm, tolerance, e0=()):
    if not np.all(np.isfinite(e1)) or np.max(np.abs(e1)) > 1e6 * e0norm:
        return NominalRun(e0, "diverges", float("inf"), float("inf"), 0.0)
    win = e1.reshape(N_WINDOWS, -1)
    env = np.max(np.abs(win), axis=1)
    last, before = env[-1], env[-2]
    growth = float(last / before) if before > 0 else (float("inf") if last > 0 else 1.0)
    # oscillation and its frequency over the last three windows (a slow cycle needs the room)
    tail = win[-3:].ravel()
    tail = tail - np.mean(tail)
    crossings = np.count_nonzero(np.signbit(tail[1:]) != np.signbit(tail[:-1]))
    freq = crossings / (2.0 * len(tail) * ts)
    oscillating = crossings >= 2
    if last <= tolerance * e0norm:
        kind = "converged"
    elif growth > 1.1:
        kind = "growing"
    elif oscillating and growth >= 0.9:
        kind = "limit cycle"
    elif growth >= 0.97:
        kind = "stalled"
    else:
        kind = "decaying"
    return NominalRun(e0, kind, float(last), growth, float(freq) if kind != "converged" else 0.0)
