"""``modelDescription.xml`` (FMI 2.0 and 3.0) and FMI 3's ``sources/buildDescription.xml``, printed
from the model's variable table.

No variable's output depends directly on an input at the same communication point (the outputs
after a step are those of its sample): every output is listed with ``dependencies=""``, so a master
sees no algebraic loop through the FMU.  Outputs with ``initial="calculated"`` (the plant's, set
by its initial state) are the initial unknowns.
"""

from __future__ import annotations

from ..codegen.render import preamble_lines, render
from .identity import token
from .variables import FmuModel, xml_attr, xml_number
from .wrapper import fmi_variables

__all__ = ["model_description", "build_description", "xml_preamble", "c_sources"]


def xml_preamble(template: str, meta: dict) -> list[str]:
    """The do-not-edit preamble inside an XML comment, which may not hold a double hyphen (so the
    command line of the last line is named, not spelt)."""
    first, spec, _ = preamble_lines(template, meta)
    return [first.replace(" -- ", ": "), spec,
            "Edit the spec instead, regenerate it (designer generate) and export again (designer export fmu)."]


def c_sources(model: FmuModel, fmi: int, wrapper: str) -> list[str]:
    """The C files to compile, relative to ``sources/``: the wrapper first, then the model's own."""
    return [wrapper] + sorted(n for n in model.sources if n.endswith(".c"))


def model_description(model: FmuModel, fmi: int, wrapper: str) -> str:
    """The ``modelDescription.xml`` of ``model`` for FMI ``fmi``; ``wrapper`` names its C file."""
    template = f"fmu/modelDescription{fmi}.xml.jinja"
    variables = fmi_variables(model, fmi)
    outputs = [v for v in variables if v.causality == "output"]
    initial = [v for v in outputs if v.initial == "calculated"]
    units = sorted({v.unit for v in variables if v.unit})
    if fmi == 2:  # FMI 2 refers to a variable by its 1-based position in ModelVariables
        index = {v.name: i for i, v in enumerate(variables, start=1)}
        outputs, initial = [index[v.name] for v in outputs], [index[v.name] for v in initial]
    return render(
        template,
        preamble=xml_preamble(template, model.meta),
        model=model,
        token=token(model.spec_sha256, model.kind, fmi),
        variables=variables,
        outputs=outputs,
        initial_unknowns=initial,
        units=units,
        c_sources=c_sources(model, fmi, wrapper),
        x=xml_attr,
        n=xml_number,
    )


def build_description(model: FmuModel, wrapper: str) -> str:
    """FMI 3's ``sources/buildDescription.xml``: the C99 files and libm."""
    template = "fmu/buildDescription.xml.jinja"
    return render(template, preamble=xml_preamble(template, model.meta), model=model,
                  c_sources=c_sources(model, 3, wrapper))  # fmt: skip
