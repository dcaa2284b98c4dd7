"""An FMU's variables: one table, from which both its modelDescription.xml and the C accessors of its
wrapper are printed, so the two cannot disagree on a value reference, a type or a start value."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from xml.sax.saxutils import escape

from ..errors import DesignerError
from ..laws import LAWS
from ..spec.units import derived_units, gain_unit

__all__ = ["Variable", "FmuModel", "number_variables", "unit_of", "spec_units", "xml_number", "xml_attr", "c_literal"]

#: FMI 2 type names -> FMI 3 element names
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU.

    ``type`` is the FMI 2 spelling (``Real``, ``Integer``, ``Boolean``); ``ref`` the C lvalue the
    wrapper reads and writes (``m->p.rho``), of C type ``ctype``; ``retune``: a setter's change is
    validated by the model part's ``model_tuned`` (the controller's ``<name>_params_check``, in step
    mode ``<name>_retune`` at once), and discarded with every value of that call when refused.
    """

    name: str
    type: str
    causality: str  # "parameter" | "input" | "output" | "independent"
    variability: str  # "fixed" | "tunable" | "discrete" | "continuous"
    start: float | int | bool | None
    description: str
    ref: str
    ctype: str = "double"
    unit: str | None = None
    initial: str | None = None  # "exact" | "calculated"; None: the attribute is left out
    retune: bool = False
    vr: int = 0

    @property
    def fmi3_type(self) -> str:
        """The FMI 3 element name (``Float64``, ``Int32``, ``Boolean``)."""
        return FMI3_TYPES[self.type]


@dataclass(frozen=True)
class FmuModel:
    """What an FMU is built from: its identity, variables, the C sources it ships and the template
    of its model part (the wrapper's API layer is the same for every model)."""

    identifier: str  # modelIdentifier: the binary's file name
    model_name: str
    description: str
    kind: str  # "controller" | "plant": part of the instantiation token
    variables: tuple[Variable, ...]
    sources: dict[str, bytes]  # shipped under sources/ and compiled in, byte for byte
    model_template: str  # templates/fmu/<...>.c.jinja: the model part of the wrapper
    context: dict  # that template's own context
    sample_time: float
    stop_time: float
    spec_sha256: str
    meta: dict  # the preamble's version, name and spec hash
    units: dict[str, str] = field(default_factory=dict)

    def by_causality(self, causality: str) -> list[Variable]:
        """The variables of one causality, in table order."""
        return [v for v in self.variables if v.causality == causality]


def number_variables(variables) -> tuple[Variable, ...]:
    """The variables with value references 1, 2, ... in order (0 is FMI 3's ``time``); unique
    across types, as FMI 3 requires, and the same in both versions.  Names must be unique too (a
    plant parameter may not take the name of one of the FMU's signals)."""
    variables = list(variables)
    names = [v.name for v in variables] + ["time"]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise DesignerError(f"the FMU would have two variables named {', '.join(twice)}: rename the parameter")
    return tuple(dataclasses.replace(v, vr=i) for i, v in enumerate(variables, start=1))


def spec_units(spec) -> dict[str, str]:
    """The spec's ``[units]`` (variable name -> unit string) with the units that follow from them
    (:func:`designer.spec.units.derived_units`), or none: a spec without that section (or a
    grammar that lacks it) exports no unit at all rather than a guessed one."""
    units = getattr(spec, "units", None)
    if not isinstance(units, dict):
        return {}
    given = {str(k): str(v) for k, v in units.items() if isinstance(v, str) and v}
    law = LAWS.get(getattr(spec, "law", None))
    gains = {} if law is None or not given else {
        name: unit for name, template in law.gain_units.items() if (unit := gain_unit(template, given)) is not None}
    # y, e1, e2, x_d and its derivatives, w_hat, u_n, u_min/u_max, Ts follow; so do the gains whose law says how
    return {**gains, **derived_units(given)}


def unit_of(name: str, units: dict[str, str]) -> str | None:
    """The unit of the variable ``name``: its own entry, the sample time's that of ``time``."""
    if name in units:
        return units[name]
    if name in ("Ts", "time"):
        return units.get("time")
    return None


def xml_number(value) -> str:
    """A start value as xs:double / xs:int / xs:boolean text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    v = float(value)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    return repr(v)


def xml_attr(text) -> str:
    """Text escaped for an XML attribute value in double quotes."""
    return escape(str(text), {'"': "&quot;"})


def c_literal(value) -> str:
    """A start value as a C99 literal of its FMI type."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    v = float(value)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    text = repr(v)
    return text if ("e" in text or "." in text) else text + ".0"
