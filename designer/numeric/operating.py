"""A plant function over the operating range: an interval enclosure and a grid scan.

Check (g0) asks whether f is defined and g does not vanish wherever the controller may be run,
the box |x|, |y| <= input_max, at the spec's parameter values:

* :func:`enclosure` -- an interval containing every value of the expression over the box
  (:mod:`designer.symbolic.intervals`, outward rounded): ``0`` outside it *proves* g != 0 there;
* :func:`scan` -- the expression on a grid over the box (evaluated by casadi, as IEEE doubles,
  the way the generated C computes it): a non-finite value, an exact zero or a change of sign
  between neighbours is a counterexample; so is a zero the grid steps over without a change of
  sign (``1 + sin(x)`` touches 0 at -pi/2): from the smallest local minima of |expr| on the grid a
  local search goes down, and a minimum below the rounding of the values around it
  (:data:`TOUCH_TOLERANCE` of them) is a zero; a pole (``1/(x - 3.5)``) is such a zero of 1/expr.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy as sp

from ..symbolic.intervals import enclosure  # the one interval evaluator (the spec's [uncertainty] uses it too)
from .casadi_bridge import to_casadi

__all__ = ["enclosure", "scan", "Finding", "GRID_POINTS", "FLOAT32_ROUNDING"]

#: points per axis of the scan (odd: the grid holds 0 itself)
GRID_POINTS = 401
#: a local minimum of |expr| at most this fraction of |expr| at the neighbouring grid points is a
#: zero: a thousand roundings of a double, what a touching zero leaves (1 + sin(x) is 1e-16 or 0
#: near -pi/2 where its neighbours are 1); a true positive minimum is far above it
TOUCH_TOLERANCE = 1e3 * 2.0**-52
#: local minima of |expr| on the grid searched for a touching zero, smallest first
TOUCH_STARTS = 8


@dataclass
class Finding:
    """What the scan found: ``kind`` is ``"undefined"`` (a non-finite value), ``"zero"`` or
    ``"sign change"`` (between ``at`` and ``to``); None fields for nothing found."""

    kind: str
    at: tuple
    to: tuple | None = None
    value: float = math.nan
    around: float = math.nan  # "touch": |expr| at the neighbouring grid points

    def describe(self, names=("x", "y")) -> str:
        """The finding in words."""
        where = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, self.at))
        if self.kind == "undefined":
            return f"not finite ({self.value}) at {where}"
        if self.kind == "zero":
            return f"0 at {where}"
        if self.kind == "pole":
            return f"unbounded near {where} ({self.value:.3g} there): a pole between the grid points"
        if self.kind == "touch":
            return (f"{self.value:.3g} at {where}, where it is {self.around:.3g} a grid step away: it touches 0 there "
                    "without changing sign (a zero to rounding)")  # fmt: skip
        to = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, self.to))
        return f"changes sign between ({where}) and ({to}): it vanishes or is undefined in between"


#: (tiny, huge) of float: a float32 step rounds a value below ``tiny`` (half the smallest
#: subnormal) to 0 and one above ``huge`` to an infinity
FLOAT32_ROUNDING = (2.0**-150, 3.4028234663852886e38)


def scan(expr: sp.Expr, symbols, box: dict, points: int = GRID_POINTS, signs: bool = True,
         poles: bool = False, rounding: tuple | None = None) -> Finding | None:
    """The first counterexample on a ``points``-per-axis grid over ``box`` (``symbols``: the axes,
    in order): a non-finite value; with ``signs`` an exact zero, a change of sign between grid
    neighbours or a zero touched between them; with ``poles`` a pole between grid points (a zero of
    1/expr touched: ``1/(x - 3.5)``, ``tan(x)``).  ``rounding = (tiny, huge)``: the values as a
    narrower type holds them (:data:`FLOAT32_ROUNDING`), below ``tiny`` 0 and above ``huge`` infinite."""
    axes = [np.linspace(box[s][0], box[s][1], points) for s in symbols]
    if not sp.sympify(expr).free_symbols & set(symbols):  # a constant: one evaluation says it all
        return _scan_constant(expr, axes, signs, rounding)
    xs = ca.SX.sym("p", len(symbols))
    f = ca.Function("f", [xs], [to_casadi(expr, {s: xs[i] for i, s in enumerate(symbols)})])
    vals = _grid_values(f, axes, rounding)
    bad = ~np.isfinite(vals)
    if bad.any():
        idx = _first(bad)
        return Finding("undefined", _point(axes, idx), value=float(vals[idx]))
    if poles:
        found = _pole(f, xs, axes, vals, box, symbols)
        if found is not None:
            return found
    if not signs:
        return None
    found = _zero_or_sign_change(vals, axes)
    if found is not None:
        return found
    return _touch(f, axes, np.abs(vals), box, symbols)


def _first(mask) -> tuple:
    """The grid index of the first true entry of ``mask``."""
    return tuple(int(i[0]) for i in np.nonzero(mask))


def _point(axes, idx) -> tuple:
    """The coordinates of the grid index ``idx``."""
    return tuple(float(a[i]) for a, i in zip(axes, idx))


def _scan_constant(expr, axes, signs, rounding) -> Finding | None:
    """:func:`scan` of an expression free of the axes: one evaluation, reported at the box's corner."""
    with np.errstate(all="ignore"):
        value = float(ca.Function("c", [], [to_casadi(expr, {})])()["o0"])
    if rounding is not None:
        value = math.copysign(math.inf, value) if abs(value) > rounding[1] else 0.0 if abs(value) < rounding[0] \
            else value  # fmt: skip
    corner = tuple(float(a[0]) for a in axes)
    if not math.isfinite(value):
        return Finding("undefined", corner, value=value)
    return Finding("zero", corner) if signs and value == 0 else None


def _grid_values(f, axes, rounding):
    """``f`` on the grid of ``axes`` (one array dimension per axis), as ``rounding`` holds them."""
    mesh = np.meshgrid(*axes, indexing="ij")
    flat = np.vstack([m.ravel() for m in mesh])
    with np.errstate(all="ignore"):
        vals = np.asarray(f.map(flat.shape[1])(flat)).reshape(mesh[0].shape)
        if rounding is not None:
            tiny, huge = rounding
            vals = np.where(np.abs(vals) > huge, np.sign(vals) * np.inf, np.where(np.abs(vals) < tiny, 0.0, vals))
    return vals


def _pole(f, xs, axes, vals, box, symbols) -> Finding | None:
    """A pole of ``f`` between grid points: a zero of 1/f touched (``vals``: f on the grid)."""
    with np.errstate(all="ignore"):
        inv = ca.Function("inv", [xs], [1 / f(xs)])
        found = _touch(inv, axes, np.abs(1 / vals), box, symbols)
    if found is None:
        return None
    return Finding("pole", found.at, value=float(f(np.array(found.at))))


def _zero_or_sign_change(vals, axes) -> Finding | None:
    """An exact zero on the grid, else the first change of sign between neighbours along an axis."""
    zero = vals == 0
    if zero.any():
        return Finding("zero", _point(axes, _first(zero)))
    sgn = np.sign(vals)
    for axis in range(vals.ndim):
        change = np.diff(sgn, axis=axis) != 0
        if change.any():
            idx = _first(change)
            nxt = tuple(i + (1 if k == axis else 0) for k, i in enumerate(idx))
            return Finding("sign change", _point(axes, idx), _point(axes, nxt))
    return None


def _touch(f, axes, mag, box, symbols) -> Finding | None:
    """A zero of a function that keeps its sign (``mag``: its |values| on the grid): from the
    :data:`TOUCH_STARTS` smallest local minima of ``mag``, relative to their neighbours, a bounded
    Nelder-Mead search; a minimum below :data:`TOUCH_TOLERANCE` of the neighbours' values."""
    from scipy.ndimage import maximum_filter, minimum_filter
    from scipy.optimize import minimize

    lowest = mag == minimum_filter(mag, size=3, mode="nearest")
    around = maximum_filter(mag, size=3, mode="nearest")  # a non-finite neighbour: no reference
    idx = np.argwhere(lowest & (mag < around) & np.isfinite(around))
    if not len(idx):
        return None
    ratio = np.array([mag[tuple(i)] / around[tuple(i)] for i in idx])
    bounds = [box[s] for s in symbols]
    steps = [float(a[1] - a[0]) if len(a) > 1 else 0.0 for a in axes]

    def absval(p):
        v = float(f(np.clip(p, [b[0] for b in bounds], [b[1] for b in bounds])))
        return abs(v) if math.isfinite(v) else math.inf

    for k in np.argsort(ratio)[:TOUCH_STARTS]:
        i = tuple(idx[k])
        start = np.array([float(a[j]) for a, j in zip(axes, i)])
        with np.errstate(all="ignore"):
            res = minimize(absval, start, method="Nelder-Mead", bounds=bounds,
                           options={"xatol": 1e-13 * max(1.0, *np.abs(start)), "fatol": 0.0, "maxiter": 2000,
                                    "initial_simplex": _simplex(start, steps, bounds)})  # fmt: skip
        ref = float(around[i])
        if res.fun <= TOUCH_TOLERANCE * ref:
            return Finding("touch", tuple(float(v) for v in res.x), value=float(res.fun), around=ref)
    return None


def _simplex(start, steps, bounds):
    """A Nelder-Mead simplex of half a grid step about ``start``, inside ``bounds``."""
    pts = [start.copy()]
    for j, h in enumerate(steps):
        p = start.copy()
        p[j] = p[j] + h / 2 if p[j] + h / 2 <= bounds[j][1] else p[j] - h / 2
        pts.append(p)
    return np.array(pts)
