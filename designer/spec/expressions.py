"""Safe parsing of the spec's plant expressions into sympy.

An expression string is tokenised and parsed by Python's own grammar (:func:`ast.parse` in
``eval`` mode), then converted node by node into sympy objects through a whitelist.  No string
ever reaches ``eval``, ``exec`` or ``sympify``: a node that is not on the whitelist is rejected
before anything is built, so attribute access, subscripts, lambdas, comprehensions, keyword
arguments and calls to anything but the plain math functions below cannot get through.

Accepted
    numbers (finite ``int`` / ``float`` literals), the names ``x``, ``y``, ``pi`` and the
    declared plant parameters, ``+ - * / **`` (``^`` is refused: it would bind looser than +),
    unary ``+``/``-``, parentheses, and calls of the function catalogue
    (:mod:`designer.symbolic.catalogue`) with positional arguments.

Size limit (:data:`MAX_CHARS`, :data:`MAX_NODES`, :data:`MAX_DEPTH`)
    at most 1000 characters, 200 syntax-tree nodes and 100 levels of nesting.  A constant
    exponent must not exceed :data:`MAX_CONST_EXPONENT` in magnitude, and every constant
    sub-expression must evaluate to a finite real number, so that no input can make sympy build
    a huge integer or an infinity.
"""

from __future__ import annotations

import ast
import math

import sympy as sp

from ..errors import SpecError
from ..symbolic import catalogue

MAX_CHARS = 1000
MAX_NODES = 200
MAX_DEPTH = 100
MAX_CONST_EXPONENT = 64

#: name -> (sympy constructor, number of arguments): the function catalogue's
FUNCTIONS = {f.name: (f.sympy, f.arity) for f in catalogue.FUNCTIONS}
CONSTANTS = catalogue.CONSTANTS

_BINOPS = {
    ast.Add: lambda a, b: sp.Add(a, b),
    ast.Sub: lambda a, b: sp.Add(a, -b),
    ast.Mult: lambda a, b: sp.Mul(a, b),
    ast.Div: lambda a, b: sp.Mul(a, sp.Pow(b, -1)),
    ast.Pow: None,  # handled separately: exponent bound
}


def parse_expression(text, key: str, names: dict[str, sp.Symbol]) -> sp.Expr:
    """Parse one spec expression.

    Parameters
    ----------
    text : object
        The TOML value; must be a string.
    key : str
        Dotted spec key, used in every error message.
    names : dict
        Allowed free names and the sympy symbols they stand for.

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
    return _Builder(key, names).build(tree.body, 0)


class _Builder:
    def __init__(self, key, names):
        self.key = key
        self.names = names

    def fail(self, msg):
        raise SpecError(self.key, msg)

    def build(self, node, depth):
        if depth > MAX_DEPTH:
            self.fail(f"expression is nested deeper than {MAX_DEPTH} levels")
        d = depth + 1
        if isinstance(node, ast.Constant):
            return self.constant(node.value)
        if isinstance(node, ast.Name):
            if node.id in self.names:
                return self.names[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in FUNCTIONS:
                self.fail(f"'{node.id}' is a function and must be called, e.g. {node.id}(x)")
            allowed = ", ".join(sorted(self.names) + sorted(CONSTANTS))
            self.fail(f"unknown name '{node.id}' (allowed: {allowed})")
        if isinstance(node, ast.UnaryOp):
            arg = self.build(node.operand, d)
            if isinstance(node.op, ast.USub):
                return self.finite(-arg)
            if isinstance(node.op, ast.UAdd):
                return arg
            self.fail(f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op is ast.BitXor:
                self.fail("'^' is not a power here (it would bind looser than +); write ** instead")
            if op not in _BINOPS:
                self.fail(f"operator {op.__name__} is not allowed (use + - * / **)")
            left = self.build(node.left, d)
            right = self.build(node.right, d)
            if _BINOPS[op] is None:
                return self.power(left, right)
            return self.finite(_BINOPS[op](left, right))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                self.fail("only plain math functions may be called (no attributes or methods)")
            fname = node.func.id
            if fname not in FUNCTIONS:
                self.fail(f"call of '{fname}' is not allowed (allowed: {', '.join(FUNCTIONS)})")
            if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
                self.fail(f"'{fname}' takes positional arguments only")
            func, arity = FUNCTIONS[fname]
            if len(node.args) != arity:
                self.fail(f"'{fname}' takes {arity} argument(s), got {len(node.args)}")
            return self.finite(func(*[self.build(a, d) for a in node.args]))
        if isinstance(node, ast.Attribute):
            self.fail("attribute access is not allowed in an expression")
        self.fail(f"{type(node).__name__} is not allowed in an expression")

    def constant(self, value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"literal {value!r} is not a real number")
        if isinstance(value, int):
            if abs(value) > 10**15:
                self.fail(f"integer literal {value} is too large (limit 1e15)")
            return sp.Integer(value)
        if not math.isfinite(value):
            self.fail(f"literal {value!r} is not finite")
        if value.is_integer() and abs(value) <= 10**15:
            return sp.Integer(int(value))
        return sp.Float(value)  # 53-bit mantissa: the literal's double exactly

    def power(self, base, exponent):
        if exponent.is_number:
            ev = complex(exponent.evalf())
            if ev.imag != 0 or abs(ev.real) > MAX_CONST_EXPONENT:
                self.fail(f"constant exponent {exponent} is outside [-{MAX_CONST_EXPONENT}, {MAX_CONST_EXPONENT}]")
        return self.finite(sp.Pow(base, exponent))

    def finite(self, expr):
        """Constant sub-expressions must be finite real numbers (no 1/0, log(0), sqrt(-1))."""
        if expr.is_number:
            if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
                self.fail(f"constant sub-expression {expr} is not a finite number")
            try:
                val = complex(expr.evalf(20))
            except (TypeError, ValueError, OverflowError):
                self.fail(f"constant sub-expression {expr} cannot be evaluated")
            if not (math.isfinite(val.real) and abs(val.imag) <= 1e-15 * max(1.0, abs(val.real))):
                self.fail(f"constant sub-expression {expr} is not a finite real number")
        return expr
