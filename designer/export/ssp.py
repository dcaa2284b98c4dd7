"""The closed loop as an SSP 1.0 package: ``SystemStructure.ssd`` connecting the controller FMU and
the plant FMU, both under ``resources/``.

The plant's outputs carry the names of the controller's inputs (x, y, xd, xd_dot, xd_ddot,
ude_enable) and the controller's u drives the plant's u, so every connection joins two variables of
one name.  The loop ``designer simulate`` runs is the Gauss-Seidel order, controller first, at the
step Ts; a Jacobi master (every FMU stepped, then the values exchanged) adds one sample of delay on
u.
"""

from __future__ import annotations

from ..codegen.render import render
from ..errors import DesignerError
from .archive import zip_bytes
from .description import xml_preamble
from .variables import FmuModel, xml_attr, xml_number

__all__ = ["ssd_text", "ssp_bytes", "loop_connections", "CONTROLLER", "PLANT", "fmu_resource"]

#: the component names of the system
CONTROLLER, PLANT = "controller", "plant"
SSD_TEMPLATE = "fmu/SystemStructure.ssd.jinja"


def fmu_resource(model: FmuModel) -> str:
    """Where the package holds the FMU of ``model``."""
    return f"resources/{model.identifier}.fmu"


def loop_connections(ctrl: FmuModel, plant: FmuModel) -> list[tuple[str, str, str, str]]:
    """(start element, start connector, end element, end connector) of the loop: every controller
    input from the plant output of its name, the plant's u from the controller's."""
    outs = {v.name for v in plant.by_causality("output")}
    missing = [v.name for v in ctrl.by_causality("input") if v.name not in outs]
    if missing:
        raise DesignerError(f"the plant FMU provides no {', '.join(missing)} for the controller's inputs")
    conns = [(PLANT, v.name, CONTROLLER, v.name) for v in ctrl.by_causality("input")]
    return conns + [(CONTROLLER, "u", PLANT, "u")]


def ssd_text(ctrl: FmuModel, plant: FmuModel) -> str:
    """The ``SystemStructure.ssd`` of the loop."""
    comps = [{"name": CONTROLLER, "model": ctrl}, {"name": PLANT, "model": plant}]
    for c in comps:
        c["source"] = fmu_resource(c["model"])
        c["connectors"] = [v for v in c["model"].variables if v.causality in ("input", "output")]
    return render(
        SSD_TEMPLATE,
        preamble=xml_preamble(SSD_TEMPLATE, ctrl.meta),
        name=ctrl.meta["name"],
        description=f"{ctrl.identifier} in closed loop with {plant.identifier}: step Ts = {ctrl.sample_time!r} s, "
                    "Gauss-Seidel with the controller first reproduces designer simulate",
        components=comps,
        connections=loop_connections(ctrl, plant),
        stop_time=plant.stop_time,
        x=xml_attr,
        n=xml_number,
    )


def ssp_bytes(ctrl: FmuModel, plant: FmuModel, ctrl_fmu: bytes, plant_fmu: bytes) -> bytes:
    """The SSP package: the SSD and both FMUs."""
    return zip_bytes({"SystemStructure.ssd": ssd_text(ctrl, plant).encode("utf-8"),
                      fmu_resource(ctrl): ctrl_fmu, fmu_resource(plant): plant_fmu})  # fmt: skip
