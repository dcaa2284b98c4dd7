"""The estimator's low-pass filter G_f(s), eqs. (21) and (24), and its state-space realisation.

The filter is defined once, as a rational function of ``s``.  The checks read its properties
from that function; :func:`realize` turns it into the state equations the generated code
integrates, so the printed estimator is the same object the checks reasoned about.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

s = sp.Symbol("s")


@dataclass(frozen=True)
class Filter:
    order: int
    gf: sp.Expr  # G_f(s)
    T: sp.Symbol
    k: sp.Symbol | None

    @property
    def equation(self) -> str:
        return "(21)" if self.order == 1 else "(24)"

    def num_den(self):
        num, den = sp.fraction(sp.together(self.gf))
        return sp.expand(num), sp.expand(den)


def lowpass(order: int, T: sp.Symbol, k: sp.Symbol | None = None) -> Filter:
    """G_f of eq. (21) (order 1) or eq. (24) (order 2)."""
    if order == 1:
        return Filter(1, 1 / (T * s + 1), T, None)
    if order == 2:
        return Filter(2, 1 / (T**2 * s**2 + 2 * T * k * s + 1), T, k)
    raise ValueError(order)


def realize(tf: sp.Expr):
    """Controllable-canonical realisation ``z' = A z + B v``, ``out = C z + D v`` of a proper tf.

    When the numerator is a constant the state is scaled so that ``C = [1, 0, ...]``: the
    first state is then the filter output itself and the others its derivatives, which reads
    naturally in the generated code (for (24): ``z0 = w_hat``, ``z1 = d/dt w_hat``).
    """
    num, den = sp.fraction(sp.together(tf))
    dp = sp.Poly(sp.expand(den), s)
    np_ = sp.Poly(sp.expand(num), s)
    n = dp.degree()
    if np_.degree() > n:
        raise ValueError("improper transfer function")
    lead = dp.LC()
    # cancel: the coefficients are rational in the gains, and cancel is their canonical form
    a = [sp.cancel(c / lead) for c in reversed(dp.all_coeffs())]  # a0..an (an = 1)
    b_full = [sp.cancel(c / lead) for c in reversed(np_.all_coeffs())] + [0] * (n + 1)
    b = b_full[: n + 1]
    D = b[n]
    # strictly proper part numerator coefficients: b_i - D*a_i
    bs = [sp.cancel(b[i] - D * a[i]) for i in range(n)]
    A = sp.zeros(n, n)
    for i in range(n - 1):
        A[i, i + 1] = 1
    for j in range(n):
        A[n - 1, j] = -a[j]
    B = sp.zeros(n, 1)
    B[n - 1] = 1
    C = sp.Matrix([bs])
    if all(c == 0 for c in bs[1:]) and bs[0] != 0:
        scale = bs[0]
        B = B * scale
        C = sp.Matrix([[1] + [0] * (n - 1)])
    return A, B, C, sp.Matrix([[D]])


def realize_miso(tfs):
    """Observable-canonical realisation of ``y = sum_j tfs[j](s) * u_j`` (proper, one output).

    Returns ``(A, [B_j], C, [D_j])`` with ``C = [1, 0, ...]``: the first state plus the
    feedthrough is the output.  Used for the classical UDE, whose estimate combines ``s*Gf`` on
    e2 with ``-Gf`` on tau so that no signal is ever differentiated.
    """
    fracs = [sp.fraction(sp.together(sp.cancel(tf))) for tf in tfs]
    den = sp.Poly(fracs[0][1], s)
    for _, d in fracs[1:]:
        den = den.lcm(sp.Poly(d, s))
    den = sp.Poly(sp.expand(den.as_expr() / den.LC()), s)
    n = den.degree()
    a = den.all_coeffs()  # [1, a_{n-1}, ..., a_0]
    A = sp.zeros(n, n)
    for i in range(n):
        A[i, 0] = -a[i + 1]
        if i + 1 < n:
            A[i, i + 1] = 1
    Bs, Ds = [], []
    for num, d in fracs:
        full = sp.Poly(sp.expand(num * sp.cancel(den.as_expr() / d)), s)
        q, r = sp.div(full, den)
        if q.degree() > 0:
            raise ValueError("improper transfer function")
        Ds.append(sp.simplify(q.as_expr()))
        rc = r.all_coeffs()
        rc = [0] * (n - len(rc)) + rc  # descending, length n
        Bs.append(sp.Matrix([sp.simplify(c) for c in rc]))
    C = sp.Matrix([[1] + [0] * (n - 1)])
    return A, Bs, C, Ds


def transfer(A, B, C, D):
    """``C (sI - A)^-1 B + D`` as a rational function of s in lowest terms (used to verify realize)."""
    n = A.shape[0]
    return sp.cancel((C * (s * sp.eye(n) - A).adjugate() * B)[0, 0] / (s * sp.eye(n) - A).det() + D[0, 0])
