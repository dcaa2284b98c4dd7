"""Control laws: symbolic definitions only, one module per law, and their registry.

:data:`REGISTRY` is the one place a law is registered: one entry per law -- the module under
``designer/laws/`` that defines it (its ``LAW``) and the variants the comparison simulates of it
(none: the law is not compared).  From it :data:`LAWS` maps ``controller.law`` to the law object
and :data:`VARIANTS` lists the variants in the comparison's order (the paper's), with the label,
colour and line style every figure, table and report uses (the paper's colours: proposed blue,
FOSM red, NTSMC green, PID magenta, FTSMC cyan, CFTC yellow; the classical-UDE variant dashed
violet).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

from .base import EstimatorFilter, Gain, Law, LawContext, LawParts, LawRecord, Param, Signal, State, signal

__all__ = [
    "BY_VARIANT",
    "LAWS",
    "REGISTRY",
    "VARIANTS",
    "EstimatorFilter",
    "Gain",
    "Law",
    "LawContext",
    "LawParts",
    "LawRecord",
    "Param",
    "Signal",
    "State",
    "Variant",
    "signal",
    "style",
    "variant_key",
]  # fmt: skip


@dataclass(frozen=True)
class Variant:
    """A law as the comparison runs it: the law, the gains it forces, and how it is drawn."""

    key: str
    law: str
    label: str
    colour: str
    linestyle: str = "-"
    forced: dict = field(default_factory=dict)


#: the registry, one entry per law in the comparison's order: the law's module under designer/laws/
#: (it defines ``LAW``) and the variants the comparison simulates of it
REGISTRY = (
    ("ntsm_ude", Variant("ntsm_ude", "ntsm_ude", "NTSM+UDE (proposed)", "blue", forced={"estimator": "paper"}),
     Variant("ntsm_ude_classical", "ntsm_ude", "NTSM + classical UDE", "#6a5acd", "--", {"estimator": "classical"})),
    ("fosm", Variant("fosm", "fosm", "FOSM", "red")),
    ("ntsmc", Variant("ntsmc", "ntsmc", "NTSMC", "green")),
    ("pid", Variant("pid", "pid", "PID", "magenta")),
    ("ftsmc", Variant("ftsmc", "ftsmc", "FTSMC", "cyan")),
    ("cftc", Variant("cftc", "cftc", "CFTC", "#e6c200")),  # yellow, darkened enough to read on white
    ("custom",),  # a law written in the spec: never a variant of the comparison
)


def _law(module: str) -> Law:
    law = importlib.import_module(f"{__name__}.{module}").LAW
    if not isinstance(law, Law) or law.key != module:
        raise TypeError(f"designer.laws.{module}.LAW must be a Law whose key is {module!r}")
    return law


LAWS = {law.key: law for law in (_law(module) for module, *_ in REGISTRY)}
VARIANTS = tuple(v for _, *variants in REGISTRY for v in variants)
BY_VARIANT = {v.key: v for v in VARIANTS}


def variant_key(law: str, gains: dict) -> str:
    """The variant a law with these gains is (``ntsm_ude`` with the classical estimator is
    ``ntsm_ude_classical``)."""
    for v in VARIANTS:
        if v.law == law and all(gains.get(k) == val for k, val in v.forced.items()):
            return v.key
    return law


def style(key: str):
    """``(label, colour, line style)`` of a variant (a key outside the registry: black, solid)."""
    v = BY_VARIANT.get(key)
    if v is not None:
        return v.label, v.colour, v.linestyle
    return ("custom law (the spec's)", "black", "-") if key == "custom" else (key, "black", "-")
