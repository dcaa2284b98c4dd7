"""sympy expressions to text and back, without evaluating the text.

The proof cache (:mod:`designer.util.cache`) stores symbolic results -- a characteristic
polynomial, Hurwitz conditions, a Jacobian -- so that a retune reads them back instead of
re-deriving them.  ``sympify`` or ``eval`` on a cache file would run whatever the file says, so
:func:`loads` reads the output of :func:`sympy.srepr` with :func:`ast.parse` and builds it node
by node from a whitelist of constructors (:data:`CONSTRUCTORS`): sympy's arithmetic and atoms,
the function catalogue and the nodes of :mod:`designer.symbolic.nodes`.  Anything else -- an
unknown name, an attribute, a non-literal argument -- raises :class:`ValueError`, which the cache
treats as a miss.
"""

from __future__ import annotations

import ast

import sympy as sp

from . import catalogue
from .nodes import Bounded, Cbrt, Clamp, Finite, Positive, Select, Sig

__all__ = ["dumps", "loads", "CONSTRUCTORS", "NAMES"]

_ATOMS = ("Add", "Mul", "Pow", "Symbol", "Integer", "Rational", "Float", "Tuple", "ImmutableDenseMatrix",
          "MutableDenseMatrix", "Abs", "sign", "Max", "Min", "Piecewise", "StrictGreaterThan",
          "StrictLessThan", "GreaterThan", "LessThan", "Equality", "Unequality", "And", "Or", "Not")  # fmt: skip
#: the bare names srepr writes for sympy's singletons
NAMES = {"pi": sp.pi, "E": sp.E, "I": sp.I, "oo": sp.oo, "zoo": sp.zoo, "nan": sp.nan, "true": sp.true,
         "false": sp.false}  # fmt: skip

#: name -> constructor: everything :func:`loads` may build
CONSTRUCTORS = {
    **{name: getattr(sp, name) for name in _ATOMS},
    **{f.sympy.__name__: f.sympy for f in catalogue.FUNCTIONS if f.printed != "sqrt"},
    **{cls.__name__: cls for cls in (Sig, Clamp, Select, Finite, Bounded, Positive, Cbrt)},
}
CONSTRUCTORS["ExprCondPair"] = sp.functions.elementary.piecewise.ExprCondPair
CONSTRUCTORS["List"] = lambda *items: list(items)  # the rows of a matrix: srepr spells them as lists


def dumps(expr) -> str:
    """``srepr`` of a sympy object (expression, matrix, tuple)."""
    return sp.srepr(expr)


def loads(text: str):
    """The sympy object :func:`dumps` wrote; :class:`ValueError` for anything else."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"not an expression: {exc}") from None
    return _build(tree.body)


def _build(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool)):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and isinstance(node.operand, ast.Constant):
        return -_build(node.operand)
    if isinstance(node, ast.Name) and node.id in NAMES:
        return NAMES[node.id]
    if isinstance(node, ast.List):
        return [_build(x) for x in node.elts]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in CONSTRUCTORS:
        args = [_build(a) for a in node.args]
        kwargs = {}
        for kw in node.keywords:
            if kw.arg is None or not isinstance(kw.value, ast.Constant):
                raise ValueError("only literal keyword arguments (assumptions, precision)")
            kwargs[kw.arg] = kw.value.value
        return CONSTRUCTORS[node.func.id](*args, **kwargs)
    raise ValueError(f"not a whitelisted sympy constructor: {ast.dump(node)[:80]}")
