"""A plant function over the operating range: an interval enclosure and a grid scan.

Check (g0) asks whether f is defined and g does not vanish wherever the controller may be run,
the box |x|, |y| <= input_max, at the spec's parameter values:

* :func:`enclosure` -- an interval containing every value of the expression over the box
  (mpmath's interval arithmetic, outward rounded): ``0`` outside it *proves* g != 0 there;
* :func:`scan` -- the expression on a grid over the box (evaluated by casadi, as IEEE doubles,
  the way the generated C computes it): a non-finite value, an exact zero or a change of sign
  between neighbours is a counterexample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import mpmath
import numpy as np
import sympy as sp

from .casadi_bridge import to_casadi

__all__ = ["enclosure", "scan", "Finding", "GRID_POINTS"]

#: points per axis of the scan (odd: the grid holds 0 itself)
GRID_POINTS = 401

_IV_FUNCS = {sp.sin: mpmath.iv.sin, sp.cos: mpmath.iv.cos, sp.exp: mpmath.iv.exp}


def enclosure(expr: sp.Expr, box: dict) -> tuple[float, float] | None:
    """``(lo, hi)`` enclosing ``expr`` over ``box`` (symbol -> (lo, hi)); None when the expression
    uses what the interval arithmetic here does not cover, or may be undefined on the box."""
    iv = mpmath.iv

    def ev(e):
        if e.is_Symbol:
            lo, hi = box[e]
            return iv.mpf([lo, hi])
        if e.is_Rational:
            return iv.mpf(e.p) / e.q
        if e.is_Number or e is sp.pi:
            v = float(e)
            return iv.mpf([math.nextafter(v, -math.inf), math.nextafter(v, math.inf)])
        if e.is_Add:
            out = ev(e.args[0])
            for a in e.args[1:]:
                out = out + ev(a)
            return out
        if e.is_Mul:
            out = ev(e.args[0])
            for a in e.args[1:]:
                out = out * ev(a)
            return out
        if e.is_Pow and e.exp.is_Integer:
            b, n = ev(e.base), int(e.exp)
            if n < 0 and b.a <= 0 <= b.b:
                raise ValueError("a division by an interval holding 0")
            return b**n
        if isinstance(e, sp.Abs):
            a = ev(e.args[0])
            lo = 0 if a.a <= 0 <= a.b else min(abs(a.a), abs(a.b))
            return iv.mpf([lo, max(abs(a.a), abs(a.b))])
        f = _IV_FUNCS.get(e.func)
        if f is not None:
            return f(ev(e.args[0]))
        raise ValueError(f"no interval rule for {e.func}")

    try:
        r = ev(sp.sympify(expr))  # at mpmath.iv's own precision (53 bits), rounded outward
        lo, hi = float(r.a), float(r.b)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError, ArithmeticError):
        return None
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None


@dataclass
class Finding:
    """What the scan found: ``kind`` is ``"undefined"`` (a non-finite value), ``"zero"`` or
    ``"sign change"`` (between ``at`` and ``to``); None fields for nothing found."""

    kind: str
    at: tuple
    to: tuple | None = None
    value: float = math.nan

    def describe(self, names=("x", "y")) -> str:
        """The finding in words."""
        where = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, self.at))
        if self.kind == "undefined":
            return f"not finite ({self.value}) at {where}"
        if self.kind == "zero":
            return f"0 at {where}"
        to = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, self.to))
        return f"changes sign between ({where}) and ({to}): it vanishes or is undefined in between"


def scan(expr: sp.Expr, symbols, box: dict, points: int = GRID_POINTS, signs: bool = True) -> Finding | None:
    """The first counterexample on a ``points``-per-axis grid over ``box`` (``symbols``: the axes,
    in order): a non-finite value, and with ``signs`` an exact zero or a change of sign between
    grid neighbours."""
    axes = [np.linspace(box[s][0], box[s][1], points) for s in symbols]
    mesh = np.meshgrid(*axes, indexing="ij")
    flat = np.vstack([m.ravel() for m in mesh])
    xs = ca.SX.sym("p", len(symbols))
    f = ca.Function("f", [xs], [to_casadi(expr, {s: xs[i] for i, s in enumerate(symbols)})])
    with np.errstate(all="ignore"):
        vals = np.asarray(f.map(flat.shape[1])(flat)).reshape(mesh[0].shape)
    bad = ~np.isfinite(vals)
    if bad.any():
        idx = tuple(int(i[0]) for i in np.nonzero(bad))
        return Finding("undefined", tuple(float(a[i]) for a, i in zip(axes, idx)), value=float(vals[idx]))
    if not signs:
        return None
    zero = vals == 0
    if zero.any():
        idx = tuple(int(i[0]) for i in np.nonzero(zero))
        return Finding("zero", tuple(float(a[i]) for a, i in zip(axes, idx)))
    sgn = np.sign(vals)
    for axis in range(vals.ndim):
        change = np.diff(sgn, axis=axis) != 0
        if change.any():
            idx = tuple(int(i[0]) for i in np.nonzero(change))
            nxt = tuple(i + (1 if k == axis else 0) for k, i in enumerate(idx))
            return Finding("sign change", tuple(float(a[i]) for a, i in zip(axes, idx)),
                           tuple(float(a[i]) for a, i in zip(axes, nxt)))  # fmt: skip
    return None
