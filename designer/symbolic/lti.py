"""Linear-system facts used by the checks: Hurwitz conditions and forward-Euler step bounds."""

from __future__ import annotations

import math

import sympy as sp


def coefficients(poly_expr, s):
    """Coefficients [a_n, ..., a_0] of a polynomial in ``s``."""
    return sp.Poly(sp.expand(poly_expr), s).all_coeffs()


def hurwitz_determinants(coeffs):
    """Leading principal minors of the Hurwitz matrix of ``a_n s^n + ... + a_0`` (a_n first).

    With ``a_n > 0`` the polynomial is Hurwitz iff every returned minor is positive.
    """
    n = len(coeffs) - 1
    a = list(coeffs)

    def c(i):  # a_i in the ascending convention: coefficient of s^(n-i) is a[i]
        return a[i] if 0 <= i <= n else 0

    H = sp.Matrix(n, n, lambda r, col: c(2 * col - r + 1))
    return [sp.factor(H[:m, :m].det()) for m in range(1, n + 1)]


def drop_positive_factors(expr):
    """``expr`` with every multiplicative factor that sympy knows to be positive removed.

    The sign of the result equals the sign of ``expr``; this turns e.g.
    ``T**2*rho*(4*k**2 + 2*k*T*rho - 1)`` into ``4*k**2 + 2*k*T*rho - 1``.
    """
    expr = sp.factor(expr)
    if expr.is_positive:
        return sp.S.One
    factors = sp.Mul.make_args(expr)
    kept = [f for f in factors if not f.is_positive]
    return sp.Mul(*kept)


def hurwitz_conditions(poly_expr, s):
    """Conditions ``c > 0`` (one per Hurwitz determinant, positive factors dropped) for stability.

    Also requires the leading coefficient to be positive; returns a list of expressions ``c``.
    """
    coeffs = coefficients(poly_expr, s)
    lead = coeffs[0]
    conds = [lead] + [coeffs[-1]] + hurwitz_determinants(coeffs)
    out = []
    for c in conds:
        d = drop_positive_factors(c)
        if d != 1 and d not in out:
            out.append(d)
    return out


def euler_step_bound(pole):
    """Largest Ts with ``|1 + Ts*pole| < 1`` for a pole with negative real part.

    ``|1 + Ts*lambda|^2 < 1``  <=>  ``Ts < -2*Re(lambda)/|lambda|^2``.  Returns ``sympy.oo`` for a
    pole at the origin (forward Euler keeps an integrator marginally stable at any step).
    """
    re, im = sp.re(pole), sp.im(pole)
    mag2 = sp.simplify(re**2 + im**2)
    if mag2 == 0:
        return sp.oo
    return sp.simplify(-2 * re / mag2)


def euler_step_bound_numeric(poles) -> float:
    """Largest stable forward-Euler step for numeric poles (inf when every pole is at 0)."""
    best = math.inf
    for lam in poles:
        lam = complex(lam)
        mag2 = lam.real**2 + lam.imag**2
        if mag2 == 0.0:
            continue
        if lam.real >= 0.0:
            return 0.0
        best = min(best, -2.0 * lam.real / mag2)
    return best
