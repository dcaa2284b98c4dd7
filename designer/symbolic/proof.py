"""Proof helpers: identities in a signed variable, proven on its three sign cases.

Substituting v = t > 0, v = -t < 0 and v = 0 resolves every Abs, sign and signed power of v
into ordinary powers of the positive symbol t; derivatives in v are taken branch by branch
(never through a derivative rule of the code's own signed-power function).
"""

from __future__ import annotations

import sympy as sp


def exact(expr):
    """``expr`` with every float replaced by the rational number it stands for (a double is a
    binary fraction): a proof then holds over the reals, where floating arithmetic leaves
    ``3.7*(1/3.7)`` at 1.0000000000000002.  (A spec's own literals are exact rationals already,
    :mod:`designer.spec.expressions`.)"""
    expr = sp.sympify(expr)
    return expr.xreplace({f: sp.Rational(f) for f in expr.atoms(sp.Float)})


def branches(expr, v, t):
    return {"+": expr.subs(v, t), "-": expr.subs(v, -t), "0": expr.subs(v, 0)}


def d_dv(expr, v, t):
    """d expr / d v on each sign branch (e2 = t, e2 = -t) and at 0 as the common limit."""
    dp = sp.diff(expr.subs(v, t), t)
    dm = -sp.diff(expr.subs(v, -t), t)
    lp = sp.limit(dp, t, 0, "+")
    lm = sp.limit(dm, t, 0, "+")
    d0 = lp if sp.simplify(lp - lm) == 0 else sp.nan
    return {"+": dp, "-": dm, "0": d0}


def along(expr, e1, e2, e2dot, t):
    """Time derivative of expr(e1, e2) along e1' = e2, e2' = e2dot, branch by branch."""
    d2 = d_dv(expr, e2, t)
    d1 = sp.diff(expr, e1)
    out = {}
    for br, val in (("+", t), ("-", -t), ("0", 0)):
        out[br] = d1.subs(e2, val) * val + d2[br] * e2dot.subs(e2, val)
    return out


def same(a: dict, b: dict) -> bool:
    return all(sp.simplify(a[k] - b[k]) == 0 for k in a)


def abs_bound(expr, t):
    """An upper bound of |expr(t)| over every t, or None when none is evident.

    Triangle inequality over the terms; |sin|, |cos| <= 1.  Proven, not sampled -- and so
    conservative: the bound of 0.5 sin(t) + 0.5 cos(t) is 1, not sqrt(1/2).
    """
    expr = sp.expand(sp.sympify(expr))
    if expr.free_symbols - {t}:
        return None
    total = sp.S.Zero
    for term in sp.Add.make_args(expr):
        coeff, rest = term.as_coeff_Mul()
        bound = abs(coeff)
        for f in sp.Mul.make_args(rest):
            if f == 1:
                continue
            if isinstance(f, (sp.sin, sp.cos)):
                continue
            if f.is_number:
                bound = bound * abs(f)
                continue
            return None
        total += bound
    return sp.nsimplify(total) if total.is_Rational else total


def quadrant_derivative(V, e1, e2, e2dot):
    """V' along e1' = e2, e2' = e2dot on the four open quadrants of (e1, e2).

    Each quadrant substitutes e1 = +-a, e2 = +-b with positive symbols a, b, which resolves every
    Abs, sign and signed power; the derivatives are taken there, never through a rule of the
    code's own signed power.  Returns ``({"++": V', "+-": ..., ...}, (a, b))``.
    """
    a, b = sp.Symbol("e1_pos", positive=True), sp.Symbol("e2_pos", positive=True)
    out = {}
    for s1, v1 in (("+", a), ("-", -a)):
        for s2, v2 in (("+", b), ("-", -b)):
            q = {e1: v1, e2: v2}
            Vq = V.subs(q)
            d1 = sp.diff(Vq, a) * (1 if s1 == "+" else -1)
            d2 = sp.diff(Vq, b) * (1 if s2 == "+" else -1)
            out[s1 + s2] = sp.simplify(d1 * v2 + d2 * e2dot.subs(q))
    return out, (a, b)
