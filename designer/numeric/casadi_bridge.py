"""sympy -> casadi, a second evaluation path that shares nothing with the printers.

Used where an independent numeric evaluation of the symbolic model is wanted: the nominal-loop
simulation of check (l) and ``designer verify``'s comparison against the model itself.  The
signed power is evaluated as ``sign(v)*fabs(v)**a`` here, deliberately not in the branch form the
printers use, so a printer bug cannot hide behind a shared formula.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from ..symbolic import Bounded, Clamp, Finite, Positive, Select, Sig
from ..symbolic.catalogue import BY_SYMPY

#: sympy class -> casadi operation, from the function catalogue
_FUNCS = {cls: getattr(ca, f.casadi) for cls, f in BY_SYMPY.items()}


def _sum(e, conv):
    """The sum of the converted terms, in the order of ``e.args``."""
    out = conv(e.args[0])
    for a in e.args[1:]:
        out = out + conv(a)
    return out


def _product(e, conv):
    """The product of the converted factors, in the order of ``e.args``."""
    out = conv(e.args[0])
    for a in e.args[1:]:
        out = out * conv(a)
    return out


def _power(e, conv):
    """A power: a reciprocal, a positive integer power (constpow) or a general one."""
    b, x = e.args
    if x == -1:
        return 1 / conv(b)
    if x.is_Integer and x > 0:
        return ca.constpow(conv(b), int(x))
    return conv(b) ** conv(x)


def _sig(e, conv):
    """sign(v)|v|^a, deliberately not the printers' branch form."""
    v, a = (conv(x) for x in e.args)
    return ca.sign(v) * ca.fabs(v) ** a


def _clamp(e, conv):
    """v limited to [lo, hi]."""
    v, lo, hi = (conv(x) for x in e.args)
    return ca.if_else(v > hi, hi, ca.if_else(v < lo, lo, v))


def _select(e, conv):
    """a where c is non-zero, else b."""
    c, a, b = (conv(x) for x in e.args)
    return ca.if_else(c != 0, a, b)


def _finite(e, conv):
    """1 where every argument is finite, else 0."""
    flag = ca.DM(1.0)
    for a in e.args:  # |a| < inf is false for NaN and +-inf
        flag = flag * ca.if_else(ca.fabs(conv(a)) < ca.inf, 1.0, 0.0)
    return flag


def _bounded(e, conv):
    """1 where every argument after the first is within the first in magnitude, else 0."""
    m, *args = (conv(a) for a in e.args)
    flag = ca.DM(1.0)
    for a in args:  # false for NaN (and for +-inf below a finite bound)
        flag = flag * ca.if_else(ca.fabs(a) <= m, 1.0, 0.0)
    return flag


def _positive(e, conv):
    """1 where the argument is positive, else 0."""
    return ca.if_else(conv(e.args[0]) > 0, 1.0, 0.0)


#: node class -> its conversion ``(e, conv)``; looked up along the node's MRO, so that a subclass
#: (Step of Positive) converts as its base does
_NODES = {
    sp.Add: _sum,
    sp.Mul: _product,
    sp.Pow: _power,
    Sig: _sig,
    Clamp: _clamp,
    Select: _select,
    Finite: _finite,
    Bounded: _bounded,
    Positive: _positive,
}


def _node_rule(e):
    """The conversion of ``e``'s class (or of its nearest base) in :data:`_NODES`; None if none."""
    for cls in type(e).__mro__:
        rule = _NODES.get(cls)
        if rule is not None:
            return rule
    return None


def to_casadi(expr, env: dict):
    """Convert a sympy expression; ``env`` maps sympy symbols to casadi expressions."""
    memo = {}

    def conv(e):
        if e in memo:
            return memo[e]
        r = _conv(e)
        memo[e] = r
        return r

    def _conv(e):
        if e.is_Symbol:
            return env[e]
        if e.is_Number or e in (sp.pi, sp.E):
            return ca.DM(float(e))
        rule = _node_rule(e)
        if rule is not None:
            return rule(e, conv)
        f = _FUNCS.get(e.func)
        if f is not None:
            return f(*[conv(a) for a in e.args])
        raise ValueError(f"casadi bridge: unsupported node {e.func.__name__}")

    return conv(sp.sympify(expr))


def to_casadi_magnitude(expr, env: dict, menv: dict):
    """The magnitude of the terms that make up ``expr``: sums and products of absolute values.

    A rounding-level difference between two correct evaluation orders is a few ulps of this
    magnitude, not of the result -- which may be a tiny difference of huge terms (sigma near
    the surface, rho sigma + u_eq).  ``env`` gives values, ``menv`` magnitudes of the symbols.
    """
    memo = {}

    def val(e):
        return to_casadi(e, env)

    def mag(e):
        if e in memo:
            return memo[e]
        r = _mag(e)
        memo[e] = r
        return r

    def _mag(e):
        if e.is_Symbol:
            return menv[e]
        if e.is_Number or e in (sp.pi, sp.E):
            return ca.DM(abs(float(e)))
        if e.is_Add:
            out = mag(e.args[0])
            for a in e.args[1:]:
                out = out + mag(a)
            return out
        if e.is_Mul:
            out = mag(e.args[0])
            for a in e.args[1:]:
                out = out * mag(a)
            return out
        if e.is_Pow:
            b, x = e.args
            if x.is_Integer and x > 0:
                return ca.constpow(mag(b), int(x))
            if x.is_Number and x > 0:
                return mag(b) ** float(x)
            return ca.fabs(val(e))  # a quotient: its magnitude is its value's
        if isinstance(e, Sig) or isinstance(e, sp.Abs):
            a = e.args[1] if isinstance(e, Sig) else sp.S.One
            return mag(e.args[0]) ** to_casadi(a, env)
        if isinstance(e, Select):
            c, a, b = e.args
            return ca.if_else(val(c) != 0, mag(a), mag(b))
        if isinstance(e, Clamp):
            v, lo, hi = (mag(x) for x in e.args)
            return ca.fmin(v, ca.fmax(lo, hi))
        return ca.fabs(val(e))  # sign, Finite, bounded or elementary functions: their own value

    return mag(sp.sympify(expr))
