"""Python reference backend: ``<name>_ref.py`` (CONTRACT section 4).

The reference performs the same IEEE operations in the same order as the C (one shared
expression printer); it needs the standard library only, plus numpy in the rare branch where a
math function would raise instead of returning the IEEE value C returns.
"""

from __future__ import annotations

from ...ir import Scenario, StepIR
from ...symbolic import catalogue
from ...symbolic.names import CONFIG_FAULT_FIELD, FAULT_CONFIG
from ..render import preamble_lines, render
from ..view import fixed_params, param_checks, parts_context, sim_parts, step_view
from .printer import PyPrinter

__all__ = ["generate", "generate_sim", "FILES", "TOOLS"]

#: role -> file name over ``{name}``: a design's Python file (CONTRACT section 4)
FILES = {"reference": "{name}_ref.py"}
#: role -> file name over ``{name}`` of the tools' files (printed on request, never part of a design)
TOOLS = {"sim": "{name}_sim.py"}

#: (name, numpy ufunc) of the math functions the reference's helpers wrap: the catalogue's
MATH_FUNCTIONS = [(f.name, f.numpy) for f in catalogue.FUNCTIONS if f.printed in ("call", "sqrt")]

TEMPLATE = "python/ref.py.jinja"
SIM_TEMPLATE = "python/sim.py.jinja"


def generate(ir: StepIR, meta: dict, rules=()) -> dict[str, str]:
    """``<name>_ref.py``: the Python reference (CONTRACT section 4); ``rules`` (of
    :mod:`designer.symbolic.rules`) are printed into its ``_params_check``, as into the C's."""
    lit = PyPrinter({}, "_").literal
    # the template's own names are _-prefixed (a spec's names cannot be): no signal shadows them
    param_ref = lambda n: f"_prm.{n}"
    view = step_view(
        ir,
        printer_for=lambda names: PyPrinter(names, "_"),
        real_type="float",
        input_ref=lambda n: n,
        param_ref=param_ref,
        state_ref=lambda n: f"_st.{n}",
        copy_ref=lambda n: f"_st.{n}",  # the step reads the copies retune validated
    )
    text = render(
        TEMPLATE,
        preamble=preamble_lines(TEMPLATE, meta),
        name=ir.name,
        dtype=ir.dtype,
        checks=param_checks(ir, rules, PyPrinter({}, "_"), param_ref),
        fixed=fixed_params(ir, rules),
        config_field=CONFIG_FAULT_FIELD,
        fault_config=FAULT_CONFIG,
        constants=[(c.name, c.value) for c in ir.constants],
        params=[(p.name, lit(p.value), p.doc) for p in ir.params],
        state_fields=[(st.name, st.doc) for st in ir.states],
        in_fields=[(i.name, i.ctype, i.doc) for i in ir.inputs],
        out_fields=[(o.name, "int" if ir.output_types.get(o.name) == "int" else "float", o.doc) for o in ir.outputs],
        math_functions=MATH_FUNCTIONS,
        **view,
    )
    return {FILES["reference"].format(name=ir.name): text}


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
        world_params=[(p.name, lit(p.value), p.doc) for p in scenario.world_params],
        math_functions=MATH_FUNCTIONS,
        plant_state_fields=[(st.name, st.doc) for st in scenario.plant_ir.states],
        **ctx,
    )
    return {TOOLS["sim"].format(name=ir.name): text}
