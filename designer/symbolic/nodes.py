"""Symbolic building blocks shared by the laws, the checks and the printers.

The paper writes real powers of a signed signal, ``e2^(p/q)`` with p, q odd, meaning the real
root.  Whether that real value is odd or even in ``e2`` depends on the parity of the reduced
numerator, so two forms are needed:

* :class:`Sig` -- ``Sig(v, a) = sign(v)*|v|^a`` (odd in v; the real value of v^(m/n) for odd m);
* ``Abs(v)**a`` -- even in v; the real value of v^(m/n) for even m.

:func:`rpow` picks the right one.  ``sign(0) = 0`` throughout, so ``Sig(0, a) = 0`` for every
``a >= 0``, including ``a = 0`` where ``Sig(v, 0) = sign(v)``.

Every node has an elementary form -- ``Piecewise``, ``Abs``, ``sign`` and powers, with the
generated code's NaN rules (a NaN passes through :class:`Clamp`; :class:`Positive`,
:class:`Finite` and :class:`Bounded` give 0 for it) -- reached by ``expr.rewrite(sp.Piecewise)``
(:func:`elementary` rewrites a whole expression), and every code printer ``sympy.lambdify``
uses (math, numpy, scipy, mpmath, cupy, jax, the lambda printer) prints a node as that form, so
``sympy.lambdify(args, expr, "numpy")`` and ``(..., "math")`` accept the laws' expressions.
"""

from __future__ import annotations

import sympy as sp

#: the printer methods of the code printers ``sympy.lambdify`` may choose (``Printer.printmethod``)
_CODE_PRINTMETHODS = ("_pythoncode", "_numpycode", "_scipycode", "_cupycode", "_jaxcode", "_mpmathcode", "_cmathcode",
                      "_lambdacode", "_numexprcode", "_tensorflowcode", "_torchcode")  # fmt: skip


class _Elementary(sp.Function):
    """A node with an elementary form (:meth:`_elementary`): ``rewrite(sp.Piecewise)`` returns it
    and every code printer of :data:`_CODE_PRINTMETHODS` prints it."""

    def _elementary(self, *args):  # pragma: no cover - every node defines it
        raise NotImplementedError

    def _eval_rewrite_as_Piecewise(self, *args, **kwargs):
        return self._elementary(*args)

    def _print_as_elementary(self, printer, *args, **kwargs):
        return printer._print(self._elementary(*self.args))


def _code(self, printer, **kwargs):
    return self._print_as_elementary(printer, **kwargs)


for _name in _CODE_PRINTMETHODS:
    setattr(_Elementary, _name, _code)


def elementary(expr):
    """``expr`` with every node of this module replaced by its elementary form (``Piecewise``,
    ``Abs``, ``sign``, powers), e.g. for a printer or solver that knows only sympy's own functions.

    Parameters
    ----------
    expr : sympy expression

    Returns
    -------
    sympy expression
        Equal to ``expr`` wherever ``expr`` is defined, with the generated code's NaN rules.
    """
    return sp.sympify(expr).replace(lambda e: isinstance(e, _Elementary), lambda e: e._elementary(*e.args))


class Sig(_Elementary):
    """``sign(v)*|v|**a``: the odd ("signed") power of v."""

    nargs = 2

    def _elementary(self, v, a):
        return sp.sign(v) * sp.Abs(v) ** a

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


class Clamp(_Elementary):
    """``Clamp(v, lo, hi)``: v limited to [lo, hi]; a NaN passes through (both printers agree)."""

    nargs = 3

    def _elementary(self, v, lo, hi):
        return sp.Piecewise((hi, v > hi), (lo, v < lo), (v, True))


class Select(_Elementary):
    """``Select(c, a, b)``: a where the integer flag c is non-zero, else b (the ``ude_enable`` gate)."""

    nargs = 3

    def _elementary(self, c, a, b):
        return sp.Piecewise((a, sp.Ne(c, 0)), (b, True))

    @classmethod
    def eval(cls, c, a, b):
        if c.is_Number:
            return a if c != 0 else b
        return None


class Finite(_Elementary):
    """1 when every argument is finite (not NaN, not +-inf), else 0: the fault detector."""

    def _elementary(self, *args):
        # sympy takes a real symbol to be finite, so this form is 1 for symbols; the printers
        # below test the numbers with isfinite
        return sp.Piecewise((sp.S.One, sp.And(*[sp.Abs(a) < sp.oo for a in args])), (sp.S.Zero, True))

    def _print_as_elementary(self, printer, *args, **kwargs):
        module = getattr(printer, "_module", None) or ("mpmath" if printer.printmethod == "_mpmathcode" else "math")
        isfinite = printer._module_format(f"{module}.isfinite")
        tests = [f"{isfinite}({printer._print(a)})" for a in self.args]
        if module == "math" or module == "mpmath":
            return f"(1.0 if ({' and '.join(tests)}) else 0.0)" if tests else "1.0"
        where = printer._module_format(f"{module}.where")
        return f"{where}({' & '.join(tests)}, 1.0, 0.0)" if tests else "1.0"

    @classmethod
    def eval(cls, *args):
        if args and all(a.is_Number for a in args):
            return sp.S.One if all(a.is_finite for a in args) else sp.S.Zero
        return None


class Bounded(_Elementary):
    """``Bounded(m, a, b, ...)``: 1 when every |argument| <= m, else 0 -- 0 for a NaN or an infinity
    too (a comparison with NaN is false): the input test of the fault guard, |input| <= input_max."""

    def _elementary(self, m, *args):
        return sp.Piecewise((sp.S.One, sp.And(*[sp.Abs(a) <= m for a in args])), (sp.S.Zero, True))

    @classmethod
    def eval(cls, m, *args):
        if m.is_Number and args and all(a.is_Number for a in args):
            return sp.S.One if all(a.is_finite and abs(a) <= m for a in args) else sp.S.Zero
        return None


class Positive(_Elementary):
    """1 when v > 0, else 0 (NaN gives 0): a flag for conditional integration."""

    nargs = 1

    def _elementary(self, v):
        return sp.Piecewise((sp.S.One, v > 0), (sp.S.Zero, True))

    @classmethod
    def eval(cls, v):
        if v.is_Number:
            return sp.S.One if v > 0 else sp.S.Zero
        if v.is_positive:
            return sp.S.One
        if v.is_nonpositive:
            return sp.S.Zero
        return None


class Step(Positive):
    """``step(a)`` of a reference: Positive(a) whose derivative is 0 -- a set-point change, where
    x_d jumps and x_d', x_d'' stay 0 (the Dirac impulses of the true derivatives are not fed
    forward).  Printed and evaluated as Positive."""

    def fdiff(self, argindex=1):
        return sp.S.Zero


class Cbrt(_Elementary):
    """The real cube root of a >= 0, as the lowering evaluates it: in double precision an
    exponent-scaled bit-level first guess, two Halley steps and a Newton step (arithmetic only,
    within 3 ulp of the correctly rounded root, 0 at 0, exact over the subnormals); cbrtf in
    single precision.  Only the printed step uses it -- the model keeps its powers."""

    nargs = 1

    def _elementary(self, a):
        return a ** sp.Rational(1, 3)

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
