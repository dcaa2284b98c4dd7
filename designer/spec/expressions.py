"""Safe parsing of the spec's plant expressions into sympy.

An expression string is tokenised and parsed by Python's own grammar (:func:`ast.parse` in
``eval`` mode), then converted node by node into sympy objects through a whitelist.  No string
ever reaches ``eval``, ``exec`` or ``sympify``: a node that is not on the whitelist is rejected
before anything is built, so attribute access, subscripts, lambdas, comprehensions, keyword
arguments and calls to anything but the plain math functions below cannot get through.

Accepted
    numbers (finite ``int`` / ``float`` literals; a float literal is the exact rational of its
    decimal spelling, so identities over the reals hold in the proofs), the names ``x``, ``y``, ``pi`` and the
    declared plant parameters, ``+ - * / **`` (``^`` is refused: it would bind looser than +),
    unary ``+``/``-``, parentheses, and calls of the function catalogue
    (:mod:`designer.symbolic.catalogue`) with positional arguments.

Size limit (:data:`MAX_CHARS`, :data:`MAX_NODES`, :data:`MAX_DEPTH`)
    at most 1000 characters, 200 syntax-tree nodes and 100 levels of nesting.  A numeric
    exponent must not exceed :data:`MAX_CONST_EXPONENT` in magnitude -- also where sympy combines
    powers, ``(x**8)**16`` being ``x**128`` -- and every constant sub-expression is evaluated
    *before* sympy builds it (mpmath, whose exponent range is unbounded): it must be a real
    number, 0 or of magnitude within [:data:`MIN_CONST_MAGNITUDE`, :data:`MAX_CONST_MAGNITUDE`],
    and an exact one must fit in :data:`MAX_EXACT_BITS` bits.  So no input can make sympy build a
    huge integer, an infinity or a division by zero, and parsing costs a bounded time.
"""

from __future__ import annotations

import ast
import math
from typing import ClassVar

import mpmath
import sympy as sp

from ..errors import SpecError
from ..symbolic import catalogue

__all__ = ["parse_expression", "vocabulary", "ALLOWED_IN", "MAX_CHARS", "MAX_NODES", "MAX_DEPTH", "MAX_CONST_EXPONENT", "MAX_CONST_MAGNITUDE",
           "MIN_CONST_MAGNITUDE", "MAX_EXACT_BITS"]  # fmt: skip

MAX_CHARS = 1000
MAX_NODES = 200
MAX_DEPTH = 100
MAX_CONST_EXPONENT = 64
#: every constant (literal, constant sub-expression, coefficient sympy folds) is 0 or within
#: these magnitudes: a double's range with room for a few products
MAX_CONST_MAGNITUDE = 1e300
MIN_CONST_MAGNITUDE = 1e-300
#: bits of an exact rational constant (numerator and denominator together)
MAX_EXACT_BITS = 4096
#: digits of the mpmath evaluation of constants (a bound, not the value: sympy keeps the exact one)
_DPS = 30

#: name -> (sympy constructor, number of arguments): the function catalogue's
FUNCTIONS = {f.name: (f.sympy, f.arity) for f in catalogue.FUNCTIONS}
#: function name -> where in a spec it may be called, for the vocabularies beyond the catalogue
#: (each registered by the reader that passes it as ``functions``: :func:`vocabulary`)
ALLOWED_IN: dict[str, str] = {}


def vocabulary(where: str, functions: dict) -> dict:
    """``functions`` (name -> (arity, builder)), registered as callable ``where`` (so that a call
    elsewhere is refused with a pointer to it); returns ``functions``."""
    for name in functions:
        ALLOWED_IN[name] = where
    return functions
CONSTANTS = catalogue.CONSTANTS

_BINOPS = {
    ast.Add: lambda a, b: sp.Add(a, b),
    ast.Sub: lambda a, b: sp.Add(a, -b),
    ast.Mult: lambda a, b: sp.Mul(a, b),
    ast.Div: lambda a, b: sp.Mul(a, sp.Pow(b, -1)),
    ast.Pow: None,  # handled separately: exponent bound
}
_MP_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
              ast.Div: lambda a, b: a / b}  # fmt: skip
_SPELLING = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


def _within_range(magnitude) -> bool:
    """A non-zero magnitude (mpmath) within the constants' range, compared as the double it rounds
    to: the literal ``1e-300`` is the double nearest 10**-300, a little above the exact 10**-300 a
    sympy rational of it holds, and both must pass where the range says ``1e-300 <= |c|``."""
    return MIN_CONST_MAGNITUDE <= float(magnitude) <= MAX_CONST_MAGNITUDE


def parse_expression(text, key: str, names: dict[str, sp.Symbol], functions: dict | None = None) -> sp.Expr:
    """Parse one spec expression.

    Parameters
    ----------
    text : object
        The TOML value; must be a string.
    key : str
        Dotted spec key, used in every error message.
    names : dict
        Allowed free names and the sympy symbols they stand for.
    functions : dict, optional
        More callable names, ``name -> (arity, build)``: ``build(args, fail)`` returns the node for
        the built arguments (``fail(message)`` refuses them); the controller tables' ``sig`` and
        ``sat``.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    SpecError
        For anything that is not a small, well-formed expression over the allowed names.
    """
    if not isinstance(text, str):
        raise SpecError(key, f"must be a string holding an expression, got {type(text).__name__}")
    if len(text) > MAX_CHARS:
        raise SpecError(key, f"expression is {len(text)} characters long; the limit is {MAX_CHARS}")
    if not text.strip():
        raise SpecError(key, "expression is empty")
    bad = [c for c in text if not (" " <= c <= "~")]
    if bad:
        raise SpecError(key, f"expression contains a non-printable or non-ASCII character {bad[0]!r}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        msg = getattr(exc, "msg", None) or type(exc).__name__
        raise SpecError(key, f"syntax error in expression {text!r}: {msg}") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > MAX_NODES:
        raise SpecError(key, f"expression has {count} syntax nodes; the limit is {MAX_NODES}")
    return _Builder(key, names, functions or {}).build(tree.body, 0)


class _Builder:
    """Builds the sympy expression node by node.  A constant sub-expression (no free name) is
    evaluated first, in mpmath at :data:`_DPS` digits -- whose exponent range is unbounded, so no
    value overflows while it is bounded -- and sympy builds it only when it is a real number within
    :data:`MAX_CONST_MAGNITUDE` (and, exact, of at most :data:`MAX_EXACT_BITS` bits).  What sympy
    folds on its own (``1e300*x*1e300``, ``(x**64)**64``, ``x/(sqrt(2)**2 - 2)``) is checked on
    every node it returns."""

    def __init__(self, key, names, functions=None):
        self.key = key
        self.names = names
        self.extra = functions or {}

    def fail(self, msg):
        raise SpecError(self.key, msg)

    def build(self, node, depth):
        """The sympy expression of ``node``."""
        with mpmath.workdps(_DPS):
            return self._build(node, depth)[0]

    def _build(self, node, depth):
        """``(expr, value)``: the sympy expression and, for a constant, its mpmath value (else None)."""
        if depth > MAX_DEPTH:
            self.fail(f"expression is nested deeper than {MAX_DEPTH} levels")
        handler = self._NODES.get(type(node))
        if handler is None:
            self.fail(f"{type(node).__name__} is not allowed in an expression")
        return handler(self, node, depth + 1)

    def _constant_node(self, node, d):
        return self.constant(node.value)

    def _name(self, node, d):
        if node.id in self.names:
            return self.names[node.id], None
        if node.id in CONSTANTS:
            return CONSTANTS[node.id], mpmath.mpf(CONSTANTS[node.id].evalf(_DPS))
        if node.id in FUNCTIONS:
            self.fail(f"'{node.id}' is a function and must be called, e.g. {node.id}(x)")
        allowed = ", ".join(sorted(self.names) + sorted(CONSTANTS))
        self.fail(f"unknown name '{node.id}' (allowed: {allowed})")

    def _unary(self, node, d):
        arg, val = self._build(node.operand, d)
        if isinstance(node.op, ast.USub):
            return self.checked(-arg), (None if val is None else -val)
        if isinstance(node.op, ast.UAdd):
            return arg, val
        self.fail(f"operator {type(node.op).__name__} is not allowed")

    def _binop(self, node, d):
        op = type(node.op)
        if op is ast.BitXor:
            self.fail("'^' is not a power here (it would bind looser than +); write ** instead")
        if op not in _BINOPS:
            self.fail(f"operator {op.__name__} is not allowed (use + - * / **)")
        left, lv = self._build(node.left, d)
        right, rv = self._build(node.right, d)
        if op is ast.Pow:
            return self.power(left, lv, right, rv, node)
        if op is ast.Div and rv is not None and rv == 0:
            self.fail(f"{ast.unparse(node)} is not a finite number: a division by zero")
        value = None
        if lv is not None and rv is not None:
            value = self.bounded(_MP_BINOPS[op](lv, rv), node)
        return self.checked(_BINOPS[op](left, right)), value

    def _call(self, node, d):
        if not isinstance(node.func, ast.Name):
            self.fail("only plain math functions may be called (no attributes or methods)")
        fname = node.func.id
        if fname in self.extra:
            return self._extra_call(fname, node, d)
        if fname not in FUNCTIONS:
            elsewhere = f"; {fname}() is allowed in {ALLOWED_IN[fname]} only" if fname in ALLOWED_IN else ""
            self.fail(f"call of '{fname}' is not allowed here (allowed: {', '.join([*FUNCTIONS, *self.extra])})"
                      f"{elsewhere}")  # fmt: skip
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            self.fail(f"'{fname}' takes positional arguments only")
        func, arity = FUNCTIONS[fname]
        if len(node.args) != arity:
            self.fail(f"'{fname}' takes {arity} argument(s), got {len(node.args)}")
        built = [self._build(a, d) for a in node.args]
        value = None
        if all(v is not None for _, v in built):
            value = self._call_value(fname, [v for _, v in built], node)
        return self.checked(func(*[e for e, _ in built])), value

    def _extra_call(self, fname, node, d):
        """A call of one of the caller's ``functions`` (``sig``, ``sat``): never a constant."""
        arity, make = self.extra[fname]
        if node.keywords or len(node.args) != arity:
            self.fail(f"'{fname}' takes {arity} positional argument(s), got {len(node.args)}")
        return self.checked(make([self._build(a, d)[0] for a in node.args], self.fail)), None

    def _call_value(self, fname, values, node):
        """The mpmath value of the catalogue function ``fname`` at the constant arguments ``values``."""
        if fname == "atan2" and all(v == 0 for v in values):
            self.fail(f"constant sub-expression {ast.unparse(node)} is undefined: atan2(0, 0) is not a "
                      "finite number")  # fmt: skip
        try:
            raw = getattr(mpmath, catalogue.BY_NAME[fname].mpmath)(*values)
        except (ValueError, ZeroDivisionError, OverflowError):
            self.fail(f"constant sub-expression {ast.unparse(node)} is not a finite real number")
        return self.bounded(raw, node)

    def _attribute(self, node, d):
        self.fail("attribute access is not allowed in an expression")

    #: syntax-node type -> the method building it; any other node is refused
    _NODES: ClassVar[dict] = {ast.Constant: _constant_node, ast.Name: _name, ast.UnaryOp: _unary, ast.BinOp: _binop,
                              ast.Call: _call, ast.Attribute: _attribute}  # fmt: skip

    def constant(self, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"literal {value!r} is not a real number")
        if isinstance(value, int):
            if abs(value) > 10**15:
                self.fail(f"integer literal {value} is too large (limit 1e15)")
            return sp.Integer(value), mpmath.mpf(value)
        if not math.isfinite(value):
            self.fail(f"literal {value!r} is not finite")
        if value != 0 and not MIN_CONST_MAGNITUDE <= abs(value) <= MAX_CONST_MAGNITUDE:
            self.fail(f"literal {value!r} is outside the range of a constant, {MIN_CONST_MAGNITUDE:g} <= |c| <= "
                      f"{MAX_CONST_MAGNITUDE:g}")  # fmt: skip
        if value.is_integer() and abs(value) <= 10**15:
            return sp.Integer(int(value)), mpmath.mpf(value)
        # the decimal the literal stands for, exactly (its shortest round-trip spelling): proofs
        # then hold over the reals -- 3.7*(1/3.7) is 1, where floats leave 1.0000000000000002 --
        # and the printers give the rational's correctly rounded double, the literal's own
        return sp.Rational(repr(value)), mpmath.mpf(value)

    def power(self, base, bv, exponent, ev, node):
        text = ast.unparse(node)
        if ev is not None and abs(ev) > MAX_CONST_EXPONENT:
            self.fail(f"constant exponent {exponent} is outside [-{MAX_CONST_EXPONENT}, {MAX_CONST_EXPONENT}]")
        value = None
        if bv is not None and ev is not None:
            if bv == 0 and ev <= 0:
                self.fail(f"constant sub-expression {text} is not a finite number (0 to a power <= 0)")
            value = self.bounded(mpmath.power(bv, ev), node)
            # an exact base to an integer power: the size of the result, before it is built
            if base.is_Rational and exponent.is_Integer:
                bits = abs(int(exponent)) * (abs(base.p).bit_length() + abs(base.q).bit_length())
                if bits > MAX_EXACT_BITS:
                    self.fail(f"constant sub-expression {text} would be an exact number of {bits} bits; the limit is "
                              f"{MAX_EXACT_BITS} (write it with a decimal point to make it a float)")  # fmt: skip
        return self.checked(sp.Pow(base, exponent)), value

    def bounded(self, value, node):
        """``value`` (mpmath) of the constant ``node`` when it is a finite real number within the
        constants' range."""
        text = ast.unparse(node)
        if isinstance(value, mpmath.mpc):
            if value.imag != 0:
                self.fail(f"constant sub-expression {text} is not a finite real number")
            value = value.real
        if not mpmath.isfinite(value):
            self.fail(f"constant sub-expression {text} is not a finite number")
        if value != 0 and not _within_range(abs(value)):
            self.fail(f"constant sub-expression {text} = {mpmath.nstr(value, 3)} is outside the range of a constant, "
                      f"{MIN_CONST_MAGNITUDE:g} <= |c| <= {MAX_CONST_MAGNITUDE:g}")  # fmt: skip
        return value

    def checked(self, expr):
        """What sympy built: no infinity or NaN folded in, every number within the constants' range
        and size, every numeric exponent within the bound."""
        if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            self.fail(f"constant sub-expression of {expr} is not a finite number (a division by zero?)")
        for num in expr.atoms(sp.Number):
            if num.is_Rational and abs(num.p).bit_length() + abs(num.q).bit_length() > MAX_EXACT_BITS:
                self.fail(f"a constant of {expr} has more than {MAX_EXACT_BITS} bits")
            mag = abs(mpmath.mpf(num.p) / num.q) if num.is_Rational else abs(mpmath.mpf(num))
            if mag != 0 and not _within_range(mag):
                self.fail(f"constant {mpmath.nstr(mag, 3)} in {str(expr)[:60]} is outside the range of a constant, "
                          f"{MIN_CONST_MAGNITUDE:g} <= |c| <= {MAX_CONST_MAGNITUDE:g}")  # fmt: skip
        for pw in expr.atoms(sp.Pow):
            if pw.exp.is_number and abs(pw.exp) > MAX_CONST_EXPONENT:
                self.fail(f"{str(pw)[:60]} has an exponent outside [-{MAX_CONST_EXPONENT}, {MAX_CONST_EXPONENT}] "
                          "(powers combine: (x**8)**16 is x**128)")  # fmt: skip
        return expr
