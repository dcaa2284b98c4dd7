"""Python reference backend: ``<name>_ref.py`` (CONTRACT section 4).

The reference performs the same IEEE operations in the same order as the C (one shared
expression printer); it needs the standard library only, plus numpy in the rare branch where a
math function would raise instead of returning the IEEE value C returns.
"""

from __future__ import annotations

from ...ir import Scenario, StepIR
from ...symbolic import catalogue
from ..render import preamble_lines, render
from ..view import parts_context, sim_parts, step_view
from .printer import PyPrinter

__all__ = ["generate", "generate_sim"]

#: (name, numpy ufunc) of the math functions the reference's helpers wrap: the catalogue's
MATH_FUNCTIONS = [(f.name, f.numpy) for f in catalogue.FUNCTIONS if f.printed in ("call", "sqrt")]

TEMPLATE = "python/ref.py.jinja"
SIM_TEMPLATE = "python/sim.py.jinja"


def generate(ir: StepIR, meta: dict) -> dict[str, str]:
    """``<name>_ref.py``: the Python reference (CONTRACT section 4)."""
    lit = PyPrinter({}, "_").literal
    view = step_view(
        ir,
        printer_for=lambda names: PyPrinter(names, "_"),
        real_type="float",
        input_ref=lambda n: n,
        param_ref=lambda n: f"prm.{n}",
        state_ref=lambda n: f"st.{n}",
    )
    text = render(
        TEMPLATE,
        preamble=preamble_lines(TEMPLATE, meta),
        name=ir.name,
        dtype=ir.dtype,
        constants=ir.constants,
        params=[(n, lit(v), d) for n, v, d in ir.params],
        state_fields=[(n, d) for n, _, d in ir.states],
        in_fields=[(n, c, d) for n, c, d in ir.inputs],
        out_fields=[(n, "int" if ir.output_types.get(n) == "int" else "float", d) for n, _, d in ir.outputs],
        math_functions=MATH_FUNCTIONS,
        **view,
    )
    return {f"{ir.name}_ref.py": text}


def generate_sim(scenario: Scenario, ir: StepIR, columns, meta: dict) -> dict[str, str]:
    """``<name>_sim.py``: the same closed loop as ``<name>_sim.c``, around the Python reference."""
    lit = PyPrinter({}, "_").literal
    mk = lambda names: PyPrinter(names, "_")  # noqa: E731
    pref, sref = (lambda n: f"pp.{n}"), (lambda n: f"ps.{n}")
    ctx = parts_context(sim_parts(scenario),
                        lambda x: step_view(x, mk, "float", lambda n: n, pref, sref, local_ref=lambda n: f"{n}_v"))
    text = render(
        SIM_TEMPLATE,
        preamble=preamble_lines(SIM_TEMPLATE, meta),
        name=ir.name,
        io=scenario.io is not None,
        valve=scenario.valve,
        max_delay=scenario.max_delay,
        columns=columns,
        world_params=[(n, lit(v), d) for n, v, d in scenario.world_params],
        math_functions=MATH_FUNCTIONS,
        plant_state_fields=[(n, d) for n, _, d in scenario.plant_ir.states],
        **ctx,
    )
    return {f"{ir.name}_sim.py": text}
