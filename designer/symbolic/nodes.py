"""Symbolic building blocks shared by the laws, the checks and the printers.

The paper writes real powers of a signed signal, ``e2^(p/q)`` with p, q odd, meaning the real
root.  Whether that real value is odd or even in ``e2`` depends on the parity of the reduced
numerator, so two forms are needed:

* :class:`Sig` -- ``Sig(v, a) = sign(v)*|v|^a`` (odd in v; the real value of v^(m/n) for odd m);
* ``Abs(v)**a`` -- even in v; the real value of v^(m/n) for even m.

:func:`rpow` picks the right one.  ``sign(0) = 0`` throughout, so ``Sig(0, a) = 0`` for every
``a >= 0``, including ``a = 0`` where ``Sig(v, 0) = sign(v)``.
"""

from __future__ import annotations

import sympy as sp


class Sig(sp.Function):
    """``sign(v)*|v|**a``: the odd ("signed") power of v."""

    nargs = 2

    @classmethod
    def eval(cls, v, a):
        if a == 1:
            return v
        if a == 0:
            return sp.sign(v)
        if v.is_zero and a.is_nonnegative:
            return sp.S.Zero
        if v.is_positive:
            return v**a
        if v.is_negative:
            return -((-v) ** a)
        return None

    def fdiff(self, argindex=1):
        v, a = self.args
        if argindex == 1:
            # d/dv sign(v)|v|^a = a|v|^(a-1) away from 0; proven by case split in the checks
            return a * sp.Abs(v) ** (a - 1)
        raise sp.ArgumentIndexError(self, argindex)

    def _eval_rewrite_as_sign(self, v, a, **kwargs):
        return sp.sign(v) * sp.Abs(v) ** a

    def _eval_is_real(self):
        return self.args[0].is_real and self.args[1].is_real


class Clamp(sp.Function):
    """``Clamp(v, lo, hi)``: v limited to [lo, hi]; a NaN passes through (both printers agree)."""

    nargs = 3


class Select(sp.Function):
    """``Select(c, a, b)``: a where the integer flag c is non-zero, else b (the ``ude_enable`` gate)."""

    nargs = 3

    @classmethod
    def eval(cls, c, a, b):
        if c.is_Number:
            return a if c != 0 else b
        return None


class Finite(sp.Function):
    """1 when every argument is finite (not NaN, not +-inf), else 0: the fault detector."""

    @classmethod
    def eval(cls, *args):
        if args and all(a.is_Number for a in args):
            return sp.S.One if all(a.is_finite for a in args) else sp.S.Zero
        return None


class Bounded(sp.Function):
    """``Bounded(m, a, b, ...)``: 1 when every |argument| <= m, else 0 -- 0 for a NaN or an infinity
    too (a comparison with NaN is false): the input test of the fault guard, |input| <= input_max."""

    @classmethod
    def eval(cls, m, *args):
        if m.is_Number and args and all(a.is_Number for a in args):
            return sp.S.One if all(a.is_finite and abs(a) <= m for a in args) else sp.S.Zero
        return None


class Positive(sp.Function):
    """1 when v > 0, else 0 (NaN gives 0): a flag for conditional integration."""

    nargs = 1

    @classmethod
    def eval(cls, v):
        if v.is_Number:
            return sp.S.One if v > 0 else sp.S.Zero
        if v.is_positive:
            return sp.S.One
        if v.is_nonpositive:
            return sp.S.Zero
        return None


class Cbrt(sp.Function):
    """The real cube root of a >= 0, as the lowering evaluates it: in double precision an
    exponent-scaled bit-level first guess, two Halley steps and a Newton step (arithmetic only,
    within 3 ulp of the correctly rounded root, 0 at 0, exact over the subnormals); cbrtf in
    single precision.  Only the printed step uses it -- the model keeps its powers."""

    nargs = 1

    @classmethod
    def eval(cls, a):
        if a.is_Number and a >= 0:
            return sp.Float(float(a) ** (1.0 / 3.0)) if a != 0 else sp.S.Zero
        return None


def rpow(v, m: int, n: int):
    """Real value of ``v**(m/n)`` for odd n (the real root), as :class:`Sig` or ``Abs(v)**r``."""
    r = sp.Rational(m, n)
    if r.q % 2 == 0:
        raise ValueError(f"v^({m}/{n}) has no real value for v < 0: the reduced denominator is even")
    if r == 0:
        return sp.S.One
    if r.p % 2:
        return Sig(v, r)
    return sp.Abs(v) ** r


def real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def positive(name: str) -> sp.Symbol:
    return sp.Symbol(name, positive=True)


def sign_cases(expr, v: sp.Symbol):
    """``expr`` on the three sign cases of a real symbol ``v``: v = t > 0, v = -t < 0, v = 0.

    Substituting a positive symbol t resolves every ``Abs``, ``sign`` and :class:`Sig` of ``v``,
    so an identity that simplifies to zero in each case is proven for every real ``v``.
    """
    t = sp.Symbol(f"{v.name}_pos", positive=True)
    return {
        "v>0": sp.simplify(expr.subs(v, t)),
        "v<0": sp.simplify(expr.subs(v, -t)),
        "v=0": sp.simplify(expr.subs(v, 0)),
    }, t


def is_identically_zero(expr, v: sp.Symbol | None = None) -> bool:
    """True when ``expr`` simplifies to 0 (on each sign case of ``v`` if given)."""
    if v is None:
        return sp.simplify(expr) == 0
    cases, _ = sign_cases(expr, v)
    return all(c == 0 for c in cases.values())
