"""The rules a run-time value of each controller parameter is held to: those the spec reader holds
the spec's value to, as records (:mod:`designer.symbolic.rules`) the backends print into the
generated ``<name>_params_check`` -- so ``<name>_retune`` and the FMU's setters refuse what the
spec would refuse, and the rule is written once.

Where each rule comes from:

* every parameter: finite, and the sign its symbol assumes (the proofs rely on it: a gain with
  lower bound 0 is positive, a plant parameter keeps the sign of its spec value, state_max and
  input_max are positive);
* a law's gain: its :class:`~designer.laws.base.Gain` bounds and GAIN_MIN <= |v| <= GAIN_MAX,
  the declaration the spec reader parses it with; a custom law's gain: 0 or that magnitude range
  (:func:`designer.spec.custom.parse_custom`);
* a differentiator's parameter: positive and within [GAIN_MIN, GAIN_MAX], as [differentiator]'s
  keys are read;
* ``Ts``: the spec's range [MIN_SAMPLE_TIME, MAX_SAMPLE_TIME], and fixed after init (the
  discretisation and the FMU's communication step are built on it);
* the actuator: u_min < u_max.
"""

from __future__ import annotations

from ..laws import differentiator
from ..laws.base import GAIN_MAX, GAIN_MIN
from ..spec.load import MAX_SAMPLE_TIME, MIN_SAMPLE_TIME
from ..symbolic.rules import OrderRule, ValueRule
from .controller import Model

__all__ = ["param_rules"]


def _sign_rule(name: str, symbol) -> ValueRule:
    """Finite, with the sign the parameter's symbol assumes."""
    if symbol.is_positive:
        return ValueRule(name, gt=0.0)
    if symbol.is_negative:
        return ValueRule(name, lt=0.0)
    if symbol.is_nonnegative:
        return ValueRule(name, ge=0.0)
    if symbol.is_nonpositive:
        return ValueRule(name, le=0.0)
    return ValueRule(name)


def param_rules(model: Model) -> tuple:
    """The rules of ``model``'s parameters (module docstring): one :class:`ValueRule` per parameter,
    in the parameters' order, then the :class:`OrderRule` of the actuator."""
    spec = model.spec
    gains = {g.name: g for g in model.law.gains}
    custom = {q.name for q in model.law.params(spec.gains)} if spec.law == "custom" else set()
    dif = differentiator.names()
    out = []
    for p in model.params:
        r = _sign_rule(p.name, p.symbol)
        if p.name == "Ts":
            r = ValueRule("Ts", ge=MIN_SAMPLE_TIME, le=MAX_SAMPLE_TIME, fixed=True)
        elif p.name in gains:
            g = gains[p.name]
            r = ValueRule(p.name, gt=g.lo, lt=g.hi, magnitude=(GAIN_MIN, GAIN_MAX))
        elif p.name in custom:  # its sign kept; 0 only for a gain the spec set to 0 (no sign)
            r = ValueRule(p.name, gt=r.gt, lt=r.lt, magnitude=(GAIN_MIN, GAIN_MAX), zero=r.gt is None and r.lt is None)
        elif p.name in dif:
            r = ValueRule(p.name, gt=0.0, magnitude=(GAIN_MIN, GAIN_MAX))
        out.append(r)
    names = {p.name for p in model.params}
    if {"u_min", "u_max"} <= names:
        out.append(OrderRule("u_min", "u_max"))
    return tuple(out)
