"""Interval enclosures of a spec expression over a box: a range that holds every value.

mpmath's interval arithmetic (53 bits, rounded outward) over the expression tree: ``0`` outside
the enclosure *proves* the expression does not vanish on the box.  Conservative by construction
-- an enclosure may be wider than the true range (a symbol that appears twice is treated as two
independent ones), never narrower -- and partial: a node without a rule here, a division by an
interval holding 0, a logarithm or a fractional power of an interval reaching 0 or below (the
expression may be undefined on the box) give no enclosure (None).

Used by check (g0) for g over the operating range (:mod:`designer.numeric.operating`) and by the
spec for g over the ``[uncertainty]`` ranges (:mod:`designer.spec.uncertainty`).
"""

from __future__ import annotations

import math

import mpmath
import sympy as sp

__all__ = ["enclosure", "interval", "Undefined"]


class Undefined(ValueError):
    """The expression has no interval rule here, or may be undefined somewhere on the box."""


_iv = mpmath.iv


def _point(v) -> "mpmath.iv.mpf":
    return _iv.mpf([v, v])


def _increasing(fn, a):
    """A monotone increasing ``fn`` over the interval ``a``: from its values at the end points
    (each an interval, outward rounded)."""
    return _iv.mpf([fn(_point(a.a)).a, fn(_point(a.b)).b])


def _tanh(a):
    return 1 - 2 / (_iv.exp(2 * a) + 1)  # a appears once: the interval is tight


def _sinh(a):
    return (_iv.exp(a) - _iv.exp(-a)) / 2


def _cosh(a):
    def at(p):
        return (_iv.exp(p) + _iv.exp(-p)) / 2

    ends = [at(_point(a.a)), at(_point(a.b))]
    hi = max(e.b for e in ends)
    lo = 1 if a.a <= 0 <= a.b else min(e.a for e in ends)
    return _iv.mpf([lo, hi])


def _positive_domain(a, what):
    if not a.a > 0:
        raise Undefined(f"{what} of an interval reaching {a.a}")
    return a


def _sign(a):
    if a.a > 0:
        return _iv.mpf(1)
    if a.b < 0:
        return _iv.mpf(-1)
    return _iv.mpf([-1, 1])


def _abs(a):
    lo = 0 if a.a <= 0 <= a.b else min(abs(a.a), abs(a.b))
    return _iv.mpf([lo, max(abs(a.a), abs(a.b))])


#: one-argument functions of the catalogue with an interval rule (sin and cos: mpmath's, which
#: finds the extrema inside the interval)
_FUNCTIONS = {
    sp.sin: _iv.sin,
    sp.cos: _iv.cos,
    sp.exp: _iv.exp,
    sp.log: lambda a: _iv.log(_positive_domain(a, "log")),
    sp.tanh: lambda a: _increasing(_tanh, a),
    sp.sinh: lambda a: _increasing(_sinh, a),
    sp.cosh: _cosh,
    sp.Abs: _abs,
    sp.sign: _sign,
}


def _widened(v: float) -> mpmath.iv.mpf:
    """The float ``v`` widened by one unit of the last place either way."""
    return _iv.mpf([math.nextafter(v, -math.inf), math.nextafter(v, math.inf)])


def _symbol(e, box):
    """The range of the symbol ``e`` in ``box``."""
    if e not in box:
        raise Undefined(f"{e} has no range")
    lo, hi = box[e]
    return _iv.mpf([lo, hi])


def _sum(e, ev):
    """The sum of the terms' intervals, in the order of ``e.args``."""
    out = ev(e.args[0])
    for a in e.args[1:]:
        out = out + ev(a)
    return out


def _product(e, ev):
    """The product of the factors' intervals, in the order of ``e.args``."""
    out = ev(e.args[0])
    for a in e.args[1:]:
        out = out * ev(a)
    return out


def _power(e, ev):
    """A power with a constant exponent: integer, positive rational, or any other over b > 0."""
    b = ev(e.base)
    if e.exp.is_Integer:
        n = int(e.exp)
        if n < 0 and b.a <= 0 <= b.b:
            raise Undefined("a division by an interval holding 0")
        return b**n
    if e.exp.is_Rational and e.exp > 0 and b.a >= 0:  # sqrt(b), b**(3/2): increasing on b >= 0
        r = _iv.mpf(e.exp.p) / e.exp.q
        return _iv.mpf([0 if b.a == 0 else (_point(b.a) ** r).a, (_point(b.b) ** r).b])
    if e.exp.is_number:  # b**r, r < 0 or irrational: over b > 0 only
        return _iv.exp(ev(e.exp) * _iv.log(_positive_domain(b, "a fractional power")))
    raise Undefined("a power with a variable exponent")


#: node class -> its rule ``(e, ev)`` (looked up along the node's MRO)
_OPERATIONS = {sp.Add: _sum, sp.Mul: _product, sp.Pow: _power}


def _operation(e):
    """The rule of ``e``'s class (or of its nearest base) in :data:`_OPERATIONS`; None if none."""
    for cls in type(e).__mro__:
        rule = _OPERATIONS.get(cls)
        if rule is not None:
            return rule
    return None


def interval(expr: sp.Expr, box: dict):
    """The mpmath interval of ``expr`` over ``box`` (symbol -> ``(lo, hi)``).

    Raises
    ------
    Undefined
        A node has no rule here, a symbol is not in the box, or the expression may be undefined
        on the box.
    """

    def ev(e):
        if e.is_Symbol:
            return _symbol(e, box)
        if e.is_Rational:
            return _iv.mpf(e.p) / e.q
        if e.is_Float:
            return _widened(float(e))
        # pi, E, ...: 30 digits, widened by a unit of the last place; before the rules below, so a
        # constant sum or product (1 + sqrt(2)) is one number, not a sum of intervals
        if e.is_number and e.is_real:
            return _widened(float(e.evalf(30)))
        rule = _operation(e)
        if rule is not None:
            return rule(e, ev)
        f = _FUNCTIONS.get(e.func)
        if f is not None and len(e.args) == 1:
            return f(ev(e.args[0]))
        raise Undefined(f"no interval rule for {e.func}")

    try:
        out = ev(sp.sympify(expr))
    except Undefined:
        raise
    except (ValueError, TypeError, ArithmeticError) as exc:  # mpmath outside a function's domain
        raise Undefined(f"{type(exc).__name__}: {exc}") from None
    if not (math.isfinite(float(out.a)) and math.isfinite(float(out.b))):
        raise Undefined("the enclosure is not finite")
    return out


def enclosure(expr: sp.Expr, box: dict) -> tuple[float, float] | None:
    """``(lo, hi)`` enclosing ``expr`` over ``box`` (symbol -> (lo, hi)); None when the expression
    uses what the interval arithmetic here does not cover, or may be undefined on the box."""
    try:
        r = interval(expr, box)
    except Undefined:
        return None
    return float(r.a), float(r.b)
