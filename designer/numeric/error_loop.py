"""The nominal error loop: the law closed around the double integrator (4), symbolically.

With the nominal compensation (2) exact, the error dynamics are ``e1' = e2``, ``e2' = tau + w``,
whatever the plant.  :func:`error_loop` closes that loop around the law's own symbolic ``tau``
and states (estimator on, w = 0, saturation inactive); :func:`euler_map` steps it by forward
Euler at the spec's Ts with casadi (an evaluation path independent of the printers).  The
linear analysis, check (l) and the describing functions read it; the measured battery runs the
generated code instead (:mod:`designer.measured.battery`).
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from ..model import Model
from ..symbolic import Clamp
from .casadi_bridge import to_casadi

__all__ = ["error_loop", "euler_map"]


def error_loop(model: Model, w=0.0):
    """The nominal error loop as symbolic ``(X, Xdot)``: X = (e1, e2, law states).

    Regulation to a zero reference (x = e1, y = e2, x_d and its derivatives 0), estimator on,
    nominal plant = true plant, saturation inactive.  With the compensation (2) exact the error
    dynamics are then e1' = e2, e2' = tau + w for every law.
    """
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


def euler_map(model: Model, values=None):
    """casadi Function X[k] -> X[k+1] of the nominal error loop at the spec's parameter values."""
    X, Xdot = error_loop(model)
    values = values or model.param_values
    xs = ca.SX.sym("X", len(X))
    env = {s: xs[i] for i, s in enumerate(X)}
    env.update({sym: ca.DM(float(v)) for sym, v in values.items()})
    rhs = ca.vertcat(*[to_casadi(sp.sympify(ex), env) for ex in Xdot])
    ts = float(values[model.ts])
    return ca.Function("euler", [xs], [xs + ts * rhs]), ts
