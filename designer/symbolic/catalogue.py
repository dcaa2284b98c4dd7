"""The function catalogue: every elementary function a spec may call, defined once.

Each entry says how the function is written in a spec, built in sympy, spelled in C99 and in the
Python reference (the same name, from ``math``; the reference falls back on numpy's ufunc where
``math`` would raise instead of returning the IEEE value C returns), evaluated by casadi, and
bounded in the float32 error analysis.  Every consumer -- the spec's expression parser, the C and
Python printers, the reference's helpers, the casadi bridge, the float32 error bound, the
reserved names -- iterates this table, so a function is either supported everywhere or nowhere.

Float32 error rules (:mod:`designer.numeric.errbound`):

``lipschitz1``
    |f'| <= 1 everywhere (sin, cos): the input's bound carries over, plus libm's rounding;
``monotone``
    the image of the input interval (exp, log, sqrt, asin, acos, atan, sinh, tanh);
``even``
    decreasing then increasing about 0 (cosh): the image of the interval's magnitudes;
``tan``
    monotone between its poles: the image, or unbounded when the interval reaches a pole;
``atan2``
    the angle over the rectangle of the two inputs: attained at its corners, unbounded when the
    rectangle reaches the origin or the branch cut (x < 0, y = 0);
``abs``, ``sign``
    1-Lipschitz; exact where the decision cannot change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

__all__ = ["Function", "FUNCTIONS", "BY_NAME", "BY_SYMPY", "CONSTANTS", "names"]


@dataclass(frozen=True)
class Function:
    """One elementary function of the catalogue (module docstring)."""

    name: str  # the spec's spelling; also C99's double name, Python's math name, sympy's class name
    sympy: Callable[..., sp.Expr]  # the sympy constructor
    arity: int
    numpy: str  # numpy's ufunc of the same function: the reference's IEEE fallback
    casadi: str  # casadi's operation
    bound: str  # the float32 error rule
    printed: str = "call"  # "call": f(args) in both languages; "abs", "sign", "sqrt": printed specially

    @property
    def c(self) -> str:
        """The C99 double-precision name (the float one appends ``f``)."""
        return {"abs": "fabs"}.get(self.name, self.name)

    @property
    def mpmath(self) -> str:
        """mpmath's name of the function: the bounded evaluation of a spec's constants."""
        return {"abs": "fabs"}.get(self.name, self.name)


FUNCTIONS = (
    Function("sin", sp.sin, 1, "sin", "sin", "lipschitz1"),
    Function("cos", sp.cos, 1, "cos", "cos", "lipschitz1"),
    Function("tan", sp.tan, 1, "tan", "tan", "tan"),
    Function("asin", sp.asin, 1, "arcsin", "asin", "monotone"),
    Function("acos", sp.acos, 1, "arccos", "acos", "monotone"),
    Function("atan", sp.atan, 1, "arctan", "atan", "monotone"),
    Function("atan2", sp.atan2, 2, "arctan2", "atan2", "atan2"),
    Function("sinh", sp.sinh, 1, "sinh", "sinh", "monotone"),
    Function("cosh", sp.cosh, 1, "cosh", "cosh", "even"),
    Function("tanh", sp.tanh, 1, "tanh", "tanh", "monotone"),
    Function("exp", sp.exp, 1, "exp", "exp", "monotone"),
    Function("log", sp.log, 1, "log", "log", "monotone"),
    Function("sqrt", sp.sqrt, 1, "sqrt", "sqrt", "monotone", printed="sqrt"),
    Function("abs", sp.Abs, 1, "abs", "fabs", "abs", printed="abs"),
    Function("sign", sp.sign, 1, "sign", "sign", "sign", printed="sign"),
)
BY_NAME = {f.name: f for f in FUNCTIONS}
#: sympy class -> entry, for the nodes that stay functions (sqrt becomes a power in sympy)
BY_SYMPY = {f.sympy: f for f in FUNCTIONS if f.printed != "sqrt"}
CONSTANTS = {"pi": sp.pi}


def names() -> frozenset:
    """Every name the catalogue takes: the functions and the constants."""
    return frozenset(BY_NAME) | frozenset(CONSTANTS)
