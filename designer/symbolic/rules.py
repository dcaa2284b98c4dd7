"""What a run-time value of a parameter must satisfy: the records the backends print into the
generated ``<name>_params_check`` (C) and ``_params_check`` (Python reference), so that a value
changed at run time -- ``<name>_retune``, an FMI setter -- is held to the rules the spec reader
holds the spec's value to.

The records are derived from the spec reader's own definitions (each law's :class:`Gain` bounds,
the proofs' sign assumptions of every parameter symbol, the actuator's order, the sample time's
range), by :func:`designer.model.rules.param_rules`; here they are only data, so the printers
(which know nothing of the spec) can print them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["OrderRule", "ValueRule", "rule_texts"]


@dataclass(frozen=True)
class ValueRule:
    """One parameter's rule: finite, and every bound that is set (None: none on that side).

    ``magnitude`` = (lo, hi): lo <= |v| <= hi, or with ``zero`` also v = 0; ``fixed``: the value
    may not change after ``<name>_init`` (a retune with another value is refused).
    """

    name: str
    gt: float | None = None
    lt: float | None = None
    ge: float | None = None
    le: float | None = None
    magnitude: tuple[float, float] | None = None
    zero: bool = False
    fixed: bool = False

    def holds(self, v: float) -> bool:
        """Whether the value ``v`` satisfies the rule (the printed check, evaluated in Python)."""
        v = float(v)
        if not math.isfinite(v):
            return False
        if (self.gt is not None and not v > self.gt) or (self.lt is not None and not v < self.lt):
            return False
        if (self.ge is not None and not v >= self.ge) or (self.le is not None and not v <= self.le):
            return False
        if self.magnitude is not None and not (self.zero and v == 0.0):
            lo, hi = self.magnitude
            return lo <= abs(v) <= hi
        return True

    def describe(self) -> str:
        """The rule in words: ``"finite, > 0, 1e-12 <= |rho| <= 1e+12"``."""
        parts = ["finite"]
        for op, bound in ((">", self.gt), ("<", self.lt), (">=", self.ge), ("<=", self.le)):
            if bound is not None:
                parts.append(f"{op} {bound:g}")
        if self.magnitude is not None:
            lo, hi = self.magnitude
            parts.append(("0 or " if self.zero else "") + f"{lo:g} <= |{self.name}| <= {hi:g}")
        if self.fixed:
            parts.append("fixed after init")
        return ", ".join(parts)


@dataclass(frozen=True)
class OrderRule:
    """Two parameters in order: ``lo < hi`` (the actuator's u_min < u_max)."""

    lo: str
    hi: str

    def holds(self, values: dict) -> bool:
        """Whether ``values[lo] < values[hi]``."""
        return float(values[self.lo]) < float(values[self.hi])

    def describe(self) -> str:
        """``"u_min < u_max"``."""
        return f"{self.lo} < {self.hi}"


def rule_texts(rules, names) -> dict:
    """``{parameter: its rules in words}`` for the parameters ``names`` (a parameter without a
    :class:`ValueRule` is held to be finite; an :class:`OrderRule` is told with its upper one)."""
    named = {r.name: r for r in rules if isinstance(r, ValueRule)}
    out = {n: named.get(n, ValueRule(n)).describe() for n in names}
    for r in rules:
        if isinstance(r, OrderRule) and r.hi in out:
            out[r.hi] += f"; {r.describe()}"
    return out
