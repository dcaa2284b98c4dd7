"""Levant's first-order robust exact differentiator, defined symbolically like the laws.

With only the position measured (the rig), the law's velocity is this estimate; the model puts it
in front of the law (:func:`designer.model.build_model`) and the differentiator's states, signals
and parameters are generated, lowered and verified like every other.
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import Select, Sig
from .base import Param, State, signal

__all__ = ["levant", "names"]


def levant(L: float, lambda1: float, lambda0: float, x: sp.Symbol):
    """Levant's robust exact differentiator, first order, defined symbolically like the laws:

        z0' = -lambda1 L^(1/2) |z0 - x|^(1/2) sign(z0 - x) + z1,   z1' = -lambda0 L sign(z0 - x)

    z1 is the velocity estimate y_hat.  It is exact after a finite time for |x''| <= L; forward
    Euler at Ts leaves z1 within about lambda0 L Ts of x'.  A first-sample flag starts z0 at the
    measured x (and z1 at 0), so the estimate does not begin with a jump from z0 = 0.
    """
    Ls = sp.Symbol("dif_L", positive=True)
    l1, l0 = sp.Symbol("dif_lambda1", positive=True), sp.Symbol("dif_lambda0", positive=True)
    z0, z1 = sp.Symbol("zd0", real=True), sp.Symbol("zd1", real=True)
    first = sp.Symbol("zd_first", real=True)
    err = signal("zd_err", Select(first, 0, z0 - x), "differentiator error z0 - x (0 on the first sample)")
    z0_rate = -l1 * sp.sqrt(Ls) * Sig(err.symbol, sp.Rational(1, 2)) + z1
    z1_rate = -l0 * Ls * sp.sign(err.symbol)
    ts = sp.Symbol("Ts", positive=True)
    states = [
        State("zd0", z0, sp.S.Zero, "differentiator: position estimate z0",
              next=Select(first, x, z0 + ts * z0_rate)),
        State("zd1", z1, sp.S.Zero, "differentiator: velocity estimate z1", next=Select(first, 0, z1 + ts * z1_rate)),
        State("zd_first", first, sp.S.One, "1 until the first sample has initialised z0", next=sp.S.Zero),
    ]  # fmt: skip
    params = [
        Param("dif_L", Ls, L, "differentiator: bound L of |x''|, m/s^2"),
        Param("dif_lambda1", l1, lambda1, "differentiator gain lambda1"),
        Param("dif_lambda0", l0, lambda0, "differentiator gain lambda0"),
    ]
    y_hat = signal("y_hat", Select(first, 0, z1), "velocity estimate of the differentiator")
    return states, params, [err, y_hat]


def names() -> frozenset:
    """Every name the differentiator brings into the generated step (derived from its definition)."""
    states, params, signals = levant(1.0, 1.0, 1.0, sp.Symbol("x", real=True))
    return frozenset(x.name for x in (*states, *params, *signals))
