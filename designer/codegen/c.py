"""C99 backend: ``<name>.h`` and ``<name>.c`` (CONTRACT section 3).

Config: the element type (``double``, or ``float`` for ``precision = "float32"``), which also
selects the f-suffixed literals and the float math functions.  No heap, no recursion, no
globals: every value that persists lives in the caller's ``<name>_state_t``.
"""

from __future__ import annotations

from .printer import CPrinter
from .render import preamble_lines, render
from .view import step_view

HEADER_TEMPLATE = "c/header.h.jinja"
SOURCE_TEMPLATE = "c/source.c.jinja"
SIM_TEMPLATE = "c/sim.c.jinja"
HARNESS_TEMPLATE = "c/harness.c.jinja"
EVA_TEMPLATE = "c/eva_driver.c.jinja"
SOAK_TEMPLATE = "c/soak.c.jinja"


def generate(ir, meta) -> dict[str, str]:
    real = ir.dtype
    lit = CPrinter({}, "", real).literal
    ints = {f"in->{n}" for n, c, _ in ir.inputs if c == "int"}
    view = step_view(
        ir,
        printer_for=lambda names: CPrinter(names, f"{ir.name}_", real, int_names=ints),
        real_type=real,
        input_ref=lambda n: f"in->{n}",
        param_ref=lambda n: f"params->{n}",
        state_ref=lambda n: f"state->{n}",
    )
    common = dict(
        name=ir.name,
        NAME=ir.name.upper(),
        real=real,
        suffix="f" if real == "float" else "",
        constants=ir.constants,
        params=[(n, lit(v), d) for n, v, d in ir.params],
        state_fields=[(n, d) for n, _, d in ir.states],
        in_fields=[(n, "int" if c == "int" else real, d) for n, c, d in ir.inputs],
        out_fields=[(n, "int" if ir.output_types.get(n) == "int" else real, d) for n, _, d in ir.outputs],
        **view,
    )
    h = render(HEADER_TEMPLATE, preamble=preamble_lines(HEADER_TEMPLATE, meta), **common)
    c = render(SOURCE_TEMPLATE, preamble=preamble_lines(SOURCE_TEMPLATE, meta), **common)
    return {f"{ir.name}.h": h, f"{ir.name}.c": c}


def _interface(ir):
    real = ir.dtype
    return dict(
        name=ir.name,
        NAME=ir.name.upper(),
        real=real,
        suffix="f" if real == "float" else "",
        in_fields=[(n, "int" if c == "int" else real, d) for n, c, d in ir.inputs],
        out_fields=[(n, "int" if ir.output_types.get(n) == "int" else real, d) for n, _, d in ir.outputs],
        state_fields=[(n, d) for n, _, d in ir.states],
    )


def generate_harness(ir, meta) -> dict[str, str]:
    """``<name>_harness.c``: the stdin/stdout test harness (line protocol in the template), from
    the controller's interface alone -- for the sanitizer run and the emulated targets."""
    text = render(HARNESS_TEMPLATE, preamble=preamble_lines(HARNESS_TEMPLATE, meta), **_interface(ir))
    return {f"{ir.name}_harness.c": text}


def generate_eva_driver(ir, meta) -> dict[str, str]:
    """``<name>_eva.c``: the Frama-C EVA analysis driver -- every input over its assumed range
    [-INPUT_MAX, INPUT_MAX] (ude_enable over {0, 1}), every state over its guaranteed range
    [-state_max, state_max], the spec's parameters, one call of ``<name>_step``."""
    text = render(EVA_TEMPLATE, preamble=preamble_lines(EVA_TEMPLATE, meta), **_interface(ir))
    return {f"{ir.name}_eva.c": text}


def generate_sim(scenario, ir, columns, meta) -> dict[str, str]:
    """``<name>_sim.c``: the reference, the true plant and the closed loop around ``<name>_step``."""
    name = ir.name
    lit = CPrinter({}, "", "double").literal
    mk = lambda names: CPrinter(names, f"{name}_sim_", "double")  # noqa: E731
    ref = step_view(scenario.reference_ir, mk, "double", lambda n: n, lambda n: n, lambda n: n,
                    local_ref=lambda n: f"{n}_v")  # fmt: skip
    plant = step_view(scenario.plant_ir, mk, "double", lambda n: n, lambda n: f"pp->{n}", lambda n: f"ps->{n}")
    text = render(
        SIM_TEMPLATE,
        preamble=preamble_lines(SIM_TEMPLATE, meta),
        name=name,
        NAME=name.upper(),
        columns=columns,
        plant_params=[(n, lit(v), d) for n, v, d in scenario.plant_ir.params],
        plant_state_fields=[(n, d) for n, _, d in scenario.plant_ir.states],
        helpers=sorted(set(ref["helpers"]) | set(plant["helpers"])),
        ref=ref,
        ref_out={line.name: line.code for line in ref["outputs"]},
        plant=plant,
        out_names=[n for n, _, _ in ir.outputs],
    )
    return {f"{name}_sim.c": text}


def generate_soak(scenario, ir, meta) -> dict[str, str]:
    """``<name>_soak.c``: the long-run driver of benchmarks/soak.py; it includes
    ``<name>_sim.c`` (reference and true plant) and keeps statistics instead of a log."""
    mk = lambda names: CPrinter(names, f"{ir.name}_sim_", "double")  # noqa: E731
    plant = step_view(scenario.plant_ir, mk, "double", lambda n: n, lambda n: f"pp->{n}", lambda n: f"ps->{n}")
    text = render(SOAK_TEMPLATE, preamble=preamble_lines(SOAK_TEMPLATE, meta), plant_inits=plant["inits"],
                  out_names=[n for n, _, _ in ir.outputs], **_interface(ir))  # fmt: skip
    return {f"{ir.name}_soak.c": text}
