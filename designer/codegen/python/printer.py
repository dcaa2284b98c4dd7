"""The Python spelling of the shared step printer."""

from __future__ import annotations

from ..printer import StepPrinter, zero_sum

__all__ = ["PyPrinter"]


class PyPrinter(StepPrinter):
    """Python spelling: math-module functions wrapped so that domain errors give the IEEE value
    C would give (``nan``/``inf``) instead of raising; division by a non-constant goes through
    ``_div`` for the same reason."""

    def literal(self, value):
        return repr(float(value))

    def call(self, fname, *args):
        if fname == "fabs":
            return f"abs({args[0]})"
        return f"_{fname}({', '.join(args)})"

    def cond(self, c, a, b):
        return f"{a} if {c} else {b}"

    def flag(self, c):
        return c

    def all_finite(self, args):
        return zero_sum(args, self.literal(0.0))

    def conjunction(self, tests):
        return " and ".join(tests)

    def disjunction(self, tests):
        return " or ".join(tests)

    def divide(self, num, den, den_expr):
        if den_expr.is_number and den_expr != 0:
            return f"{num}/{den}"
        return f"_div({num}, {den})"

    def helper(self, name, *args):
        self.helpers_used.add(name)
        return f"_{name}({', '.join(args)})"
