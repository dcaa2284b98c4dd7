"""The FMU's C wrapper: the FMI API layer of ``templates/fmu/fmi<N>.c.jinja`` around the model part
of the FMU (``controller.c.jinja``, ``plant.c.jinja``), one translation unit, printed -- never
copied in -- with the accessors from the variable table."""

from __future__ import annotations

from ..codegen.render import preamble_lines, render
from .api import stubs
from .identity import token
from .variables import FmuModel, Variable, c_literal

__all__ = ["wrapper_source", "wrapper_name", "time_variable", "fmi_variables"]

#: the FMI types of each version with their C types (all a wrapper implements; others are stubs)
_TYPES = {
    2: (("Real", "fmi2Real", ("Real",)), ("Integer", "fmi2Integer", ("Integer",)),
        ("Boolean", "fmi2Boolean", ("Boolean",)), ("String", "fmi2String", ())),
    3: (("Float64", "fmi3Float64", ("Real",)), ("Int32", "fmi3Int32", ("Integer",)),
        ("Boolean", "fmi3Boolean", ("Boolean",))),
}  # fmt: skip
#: the functions the templates implement themselves
_IMPLEMENTED = {
    2: ("GetTypesPlatform", "GetVersion", "SetDebugLogging", "Instantiate", "FreeInstance", "SetupExperiment",
        "EnterInitializationMode", "ExitInitializationMode", "Terminate", "Reset", "DoStep"),
    3: ("GetVersion", "SetDebugLogging", "InstantiateCoSimulation", "FreeInstance", "EnterInitializationMode",
        "ExitInitializationMode", "Terminate", "Reset", "DoStep"),
}  # fmt: skip


def time_variable(model: FmuModel) -> Variable:
    """FMI 3's independent variable (value reference 0), read from the instance's clock."""
    return Variable("time", "Real", "independent", "continuous", None, "simulation time", "f->time",
                    unit=model.units.get("time"))  # fmt: skip


def fmi_variables(model: FmuModel, fmi: int) -> list[Variable]:
    """The model's variables as the version lists them: FMI 3 opens with ``time``."""
    return ([time_variable(model)] if fmi == 3 else []) + list(model.variables)


def wrapper_name(model: FmuModel, fmi: int) -> str:
    """The wrapper's file name under ``sources/``."""
    return f"{model.identifier}_fmi{fmi}.c"


def _accessors(model: FmuModel, fmi: int) -> list[dict]:
    variables = fmi_variables(model, fmi)
    out = []
    for fmi_type, ctype, types in _TYPES[fmi]:
        vars_ = [v for v in variables if v.type in types]
        settable = [v for v in vars_ if v.causality in ("parameter", "input")]
        out.append({"type": fmi_type, "ctype": ctype, "vars": vars_, "settable": settable,
                    "tunes": any(v.retune for v in settable),  # the setter validates (model_tuned)
                    "uses_model": any(v.ref.startswith("m->") for v in vars_)})  # fmt: skip
    return out


def wrapper_source(model: FmuModel, fmi: int) -> str:
    """The wrapper's C text for FMI ``fmi`` (2 or 3)."""
    template = f"fmu/fmi{fmi}.c.jinja"
    implemented = [f"fmi{fmi}{n}" for n in _IMPLEMENTED[fmi]]
    implemented += [f"fmi{fmi}{op}{acc['type']}" for acc in _accessors(model, fmi) for op in ("Get", "Set")]
    preamble = preamble_lines(template, model.meta)
    preamble.insert(1, f"Model part from templates/{model.model_template}.")
    return render(
        template,
        **model.context,
        preamble=preamble,
        identifier=model.identifier,
        token=token(model.spec_sha256, model.kind, fmi),
        model_template=model.model_template,
        variables=model.variables,
        accessors=_accessors(model, fmi),
        stubs=stubs(fmi, implemented),
        c_start=lambda v: c_literal(v.start),
        c_number=c_literal,
    )
