"""The C99 spelling of the shared step printer."""

from __future__ import annotations

from ..printer import C_FUNCS, StepPrinter, zero_sum

__all__ = ["CPrinter"]


class CPrinter(StepPrinter):
    """C99 spelling; ``dtype`` "float" gives f-suffixed literals and the float functions.

    ``int_names``: the spellings of int-typed values (``in->ude_enable``); a flag test on one of
    them compares with ``0``, on anything else (a real) with ``0.0`` -- operands of one essential
    type (MISRA C:2012 rule 10.4), the same comparison.
    """

    def __init__(self, names, helpers_prefix, dtype="double", int_names=frozenset()):
        super().__init__(names, helpers_prefix)
        self.dtype = dtype
        self.int_names = frozenset(int_names)

    def literal(self, value):
        text = repr(float(value))
        if "e" not in text and "." not in text:
            text += ".0"
        return text + ("f" if self.dtype == "float" else "")

    def call(self, fname, *args):
        f = C_FUNCS[fname] + ("f" if self.dtype == "float" else "")
        return f"{f}({', '.join(args)})"

    def cond(self, c, a, b):
        return f"{c} ? {a} : {b}"

    def flag(self, c):
        return f"({c} != {'0' if c in self.int_names else self.literal(0.0)})"

    def all_finite(self, args):
        return zero_sum(args, self.literal(0.0))

    def conjunction(self, tests):
        return " && ".join(tests)

    def disjunction(self, tests):
        return " || ".join(tests)

    def cube_root(self, a):
        if self.dtype == "float":
            return f"cbrtf({a})"  # single precision: the float libm function
        return self.helper("cbrt", a)
