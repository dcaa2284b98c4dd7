"""Expression printers for the C and Python backends.

Both printers share one class for the structure of an expression -- operand order, where a
division goes, how a power is evaluated -- so the C and the Python reference perform the same
IEEE operations in the same order; they differ only in spelling (function names, literal
suffixes, the conditional operator).  Integer powers up to 4 become products, ``x**0.5`` is
``sqrt``, everything else ``pow``; constants are printed with ``repr`` (17 significant digits
round-trip exactly); ``pi`` and ``E`` become literals, since C99 has no standard ``M_PI``.
"""

from __future__ import annotations

import math

import sympy as sp
from sympy.printing.codeprinter import CodePrinter
from sympy.printing.precedence import PRECEDENCE, precedence

from ..symbolic import Bounded, Finite, Positive, catalogue

__all__ = ["C_FUNCS", "StepPrinter", "TimeTerms", "zero_sum"]

#: name the printer calls -> C name (double; float variants append 'f'): the catalogue's
#: functions and the three the lowering itself uses
C_FUNCS = {f.c: f.c for f in catalogue.FUNCTIONS} | {"pow": "pow", "fabs": "fabs", "cbrt": "cbrt"}
#: the largest integer every double up to it represents exactly
_EXACT_INT = 2**53


class StepPrinter(CodePrinter):
    """Shared structure; subclasses provide spelling."""

    printmethod = "_designer_print"
    language = "designer"
    _default_settings = dict(CodePrinter._default_settings, strict=True, human=True, order="none")

    def __init__(self, names: dict, helpers_prefix: str, settings=None):
        super().__init__(settings or {})
        self.names = names
        self.hp = helpers_prefix
        self.helpers_used: set[str] = set()

    #: a :class:`TimeTerms` collecting the subexpressions of the time alone, or None (print all inline)
    time_terms = None

    def code(self, expr) -> str:
        """The expression as target-language text (unsupported nodes raise: strict mode)."""
        return self._print(sp.sympify(expr))

    def _print(self, expr, **kwargs) -> str:
        if self.time_terms is not None:
            name = self.time_terms.claim(expr, self)
            if name is not None:
                return name
        return super()._print(expr, **kwargs)

    # --- spelling hooks -------------------------------------------------------------------
    def literal(self, value: float) -> str:
        """A real constant in the target language, exactly (17 significant digits round-trip)."""
        raise NotImplementedError

    def call(self, fname: str, *args: str) -> str:
        """A call of the math function ``fname`` (a :data:`C_FUNCS` key) on printed arguments."""
        raise NotImplementedError

    def cond(self, c: str, a: str, b: str) -> str:
        """The conditional expression: ``a`` where the printed test ``c`` holds, else ``b``."""
        raise NotImplementedError

    def divide(self, num: str, den: str, den_expr) -> str:
        """``num / den``; ``den_expr`` is the sympy denominator (a language may guard it)."""
        return f"{num}/{den}"

    def flag(self, c: str) -> str:
        """The test that a printed flag is non-zero."""
        raise NotImplementedError

    def all_finite(self, args: list) -> str:
        """The test that every printed value is finite (no NaN, no infinity)."""
        raise NotImplementedError

    def conjunction(self, tests: list) -> str:
        """The printed tests all hold (short-circuit and)."""
        raise NotImplementedError

    def disjunction(self, tests: list) -> str:
        """One of the printed tests holds (short-circuit or)."""
        raise NotImplementedError

    def helper(self, name: str, *args: str) -> str:
        """A call of one of the generated file's own helpers (sig, sign, clamp, cbrt), recorded so the
        template emits it."""
        self.helpers_used.add(name)
        return f"{self.hp}{name}({', '.join(args)})"

    # --- atoms ----------------------------------------------------------------------------
    def _print_Symbol(self, expr):
        try:
            return self.names[expr]
        except KeyError:
            raise ValueError(f"printer: symbol {expr} has no name in this context") from None

    def _print_Integer(self, expr):
        return self.literal(float(int(expr)))

    _print_Zero = _print_Integer
    _print_One = _print_Integer
    _print_NegativeOne = _print_Integer

    def _print_Float(self, expr):
        return self.literal(float(expr))

    def _print_Rational(self, expr):
        # an exact quotient of two integers: the same correctly rounded division in C and Python;
        # beyond 2**53 the integers would round first, so the quotient is printed rounded instead
        if abs(expr.p) <= _EXACT_INT and expr.q <= _EXACT_INT:
            return f"({self.literal(float(expr.p))}/{self.literal(float(expr.q))})"
        return self.literal(float(expr))

    _print_Half = _print_Rational

    def _print_Pi(self, expr):
        return self.literal(math.pi)

    def _print_Exp1(self, expr):
        return self.literal(math.e)

    # --- operators ------------------------------------------------------------------------
    def _print_Mul(self, expr):
        prec = precedence(expr)
        c, e = expr.as_coeff_Mul()
        sign = ""
        if c < 0:
            expr = sp.Mul(-c, e) if c != -1 else e
            sign = "-"
        num, den = [], []
        for item in sp.Mul.make_args(expr):
            if item.is_Pow and item.exp.is_Rational and item.exp.is_negative:
                den.append(sp.Pow(item.base, -item.exp, evaluate=False) if item.exp != -1 else item.base)
            else:
                num.append(item)
        if sign and len(num) == 1 and not den:
            return sign + self.parenthesize(num[0], 0.5 * (PRECEDENCE["Pow"] + PRECEDENCE["Mul"]))
        num_s = "*".join(self.parenthesize(x, prec) for x in num) if num else self.literal(1.0)
        if not den:
            return sign + num_s
        if len(den) == 1:
            den_expr = den[0]
            den_s = self.parenthesize(den_expr, PRECEDENCE["Mul"] + 1)
        else:
            den_expr = sp.Mul(*den, evaluate=False)
            den_s = "(" + "*".join(self.parenthesize(x, prec) for x in den) + ")"
        if len(num) > 1:
            num_s = f"({num_s})"  # (a*b)/c: the evaluation order is explicit in both languages
        return sign + self.divide(num_s, den_s, den_expr)

    def _print_Pow(self, expr):
        b, e = expr.base, expr.exp
        if e.is_Integer and 2 <= int(e) <= 4:
            base = self.parenthesize(b, PRECEDENCE["Mul"] + 1)
            return "(" + "*".join([base] * int(e)) + ")"
        if e == sp.S.Half:
            return self.call("sqrt", self._print(b))
        if e.is_Rational and e.is_negative:
            return self._print_Mul(sp.Mul(sp.S.One, expr, evaluate=False))
        if isinstance(b, sp.Abs):
            return self.call("pow", self.call("fabs", self._print(b.args[0])), self._print(e))
        return self.call("pow", self._print(b), self._print(e))

    def _print_Abs(self, expr):
        return self.call("fabs", self._print(expr.args[0]))

    def _print_sign(self, expr):
        return self.helper("sign", self._print(expr.args[0]))

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name in C_FUNCS:
            return self.call(name, *[self._print(a) for a in expr.args])
        raise ValueError(f"printer: function {name} is not supported")

    def _designer_sig(self, expr):
        v, a = expr.args
        return self.helper("sig", self._print(v), self._print(a))

    def _print_Sig(self, expr):
        return self._designer_sig(expr)

    def _print_Cbrt(self, expr):
        return self.cube_root(self._print(expr.args[0]))

    def cube_root(self, a):
        """The real cube root of a printed non-negative value."""
        return self.helper("cbrt", a)

    def _print_Clamp(self, expr):
        v, lo, hi = (self._print(a) for a in expr.args)
        return self.helper("clamp", v, lo, hi)

    #: ``(test, names)``: a Select on one of the parameters ``names`` takes its first branch only
    #: where the printed ``test`` holds as well (the closed loop's quiet lanes, which know every such
    #: parameter is 0, then hold no call of the branch); None: every Select as written
    quiet = None

    def _print_Select(self, expr):
        c, a, b = expr.args
        test = self.condition(c)
        if self.quiet is not None and isinstance(c, sp.Symbol) and c.name in self.quiet[1]:
            test = "(" + self.conjunction([self.quiet[0], test]) + ")"
        return "(" + self.cond(test, self._print(a), self._print(b)) + ")"

    def condition(self, c) -> str:
        """A boolean test: Finite and Positive print as tests, anything else as "non-zero"."""
        if isinstance(c, Finite):
            return self.all_finite([self._print(a) for a in c.args])
        if isinstance(c, Bounded):  # a NaN compares false: outside any bound
            m, *args = (self._print(a) for a in c.args)
            return "(" + self.conjunction([f"({self.call('fabs', a)} <= {m})" for a in args]) + ")"
        if isinstance(c, Positive):
            return f"({self._print(c.args[0])} > {self.literal(0.0)})"
        return self.flag(self._print(c))

    def _print_Finite(self, expr):
        return "(" + self.cond(self.condition(expr), self.literal(1.0), self.literal(0.0)) + ")"

    _print_Positive = _print_Finite
    _print_Step = _print_Finite  # a reference's step(a) is Positive(a) (sympy dispatches by name first)
    _print_Bounded = _print_Finite


class TimeTerms:
    """The subexpressions of the time alone in what printers print, each printed once apart.

    The closed loop's batch entry advances many runs at one time: what the world's rates take
    from the time alone (the spec's disturbance w(t), never a parameter or a state) is computed
    once per stage time for all of them.  A printer whose ``time_terms`` is set hands every node
    it is about to print to :meth:`claim`: the first node met on the way down whose free symbols
    are the time alone -- the largest such subtree -- is printed by that printer with the terms
    off into :attr:`lines` and replaced by ``spell(i)``.  The parent prints exactly as before
    around the name, and the term exactly as it would have inline, so the arithmetic is the same
    IEEE operations in the same order either way.

    Parameters
    ----------
    t : sympy.Symbol
        The time.
    spell : callable
        ``i -> text``: how the code reads term ``i`` (e.g. ``tt->tv0``).
    """

    def __init__(self, t, spell):
        self.t, self.spell = t, spell
        self._names: dict = {}
        #: ``(index, printed expression, the expression)`` of each term, in the order met
        self.lines: list = []

    def claim(self, expr, printer):
        """The name of ``expr``'s term when it is one (printed by ``printer`` the first time),
        else None: print it as usual."""
        if not isinstance(expr, sp.Expr) or expr.is_Relational or expr.free_symbols != {self.t} or not _costly(expr):
            return None  # a test stays where its branch is; +, - and * of t cost no more than a name
        name = self._names.get(expr)
        if name is None:
            printer.time_terms = None
            try:
                code = printer.code(expr)
            finally:
                printer.time_terms = self
            self.lines.append((len(self.lines), code, expr))
            name = self._names[expr] = self.spell(len(self.lines) - 1)
        return name


def _costly(expr) -> bool:
    """``expr`` calls a function or raises to a power that is not a small integer."""
    return bool(expr.atoms(sp.Function)) or any(not (p.exp.is_Integer and abs(int(p.exp)) <= 4) for p in expr.atoms(sp.Pow))


def zero_sum(args, zero):
    """All finite: 0*v is +-0 for a finite v and NaN for +-inf or NaN, so the sum of the 0*v is
    0 exactly when every v is finite -- a multiply and an add per value, one comparison, no
    branch per value (and IEEE-exact, so C and Python decide alike)."""
    terms = " + ".join(f"{zero}*{a}" for a in args)
    return f"(({terms}) == {zero})"
