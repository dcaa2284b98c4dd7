"""Control laws: symbolic definitions only, one module per law, and their registry.

:data:`LAWS` maps ``controller.law`` to the law object; :data:`VARIANTS` lists the variants the
comparison simulates, in the paper's order, with the label, colour and line style every figure,
table and report uses (the paper's colours: proposed blue, FOSM red, NTSMC green, PID magenta,
FTSMC cyan, CFTC yellow; the classical-UDE variant dashed violet).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .base import Gain, Law, LawContext, LawParts, Param, Signal, State, signal
from .cftc import LAW as _cftc
from .custom import LAW as _custom
from .fosm import LAW as _fosm
from .ftsmc import LAW as _ftsmc
from .ntsm_ude import LAW as _ntsm_ude
from .ntsmc import LAW as _ntsmc
from .pid import LAW as _pid

__all__ = ["LAWS", "VARIANTS", "BY_VARIANT", "Variant", "variant_key", "style", "Law", "LawContext", "LawParts",
           "Param", "Signal", "State", "Gain", "signal"]  # fmt: skip

LAWS = {law.key: law for law in (_ntsm_ude, _fosm, _ntsmc, _pid, _ftsmc, _cftc, _custom)}


@dataclass(frozen=True)
class Variant:
    """A law as the comparison runs it: the law, the gains it forces, and how it is drawn."""

    key: str
    law: str
    label: str
    colour: str
    linestyle: str = "-"
    forced: dict = field(default_factory=dict)


VARIANTS = (
    Variant("ntsm_ude", "ntsm_ude", "NTSM+UDE (proposed)", "blue", forced={"estimator": "paper"}),
    Variant("ntsm_ude_classical", "ntsm_ude", "NTSM + classical UDE", "#6a5acd", "--", {"estimator": "classical"}),
    Variant("fosm", "fosm", "FOSM", "red"),
    Variant("ntsmc", "ntsmc", "NTSMC", "green"),
    Variant("pid", "pid", "PID", "magenta"),
    Variant("ftsmc", "ftsmc", "FTSMC", "cyan"),
    Variant("cftc", "cftc", "CFTC", "#e6c200"),  # yellow, darkened enough to read on white
)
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
