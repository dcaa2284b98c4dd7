"""C99 backend: ``<name>.h`` and ``<name>.c`` (CONTRACT section 3), the fixed-rate entry and the tools' files.

Config: the element type (``double``, or ``float`` for ``precision = "float32"``), which also
selects the f-suffixed literals and the float math functions.  No heap, no recursion, no
globals: every value that persists lives in the caller's ``<name>_state_t``.
"""

from __future__ import annotations

import ctypes

from ...ir import ExampleRun, IoSystems, Scenario, StepIR
from ...util.cc import STRICT
from ...symbolic.names import CONFIG_FAULT_FIELD, FAULT_CONFIG
from ...symbolic.rules import rule_texts
from ..printer import TimeTerms
from ..render import preamble_lines, render
from ..view import fixed_params, output_code, param_checks, parts_context, sim_parts, step_view
from .layout import struct_types
from .printer import CPrinter

__all__ = ["generate", "generate_isr", "generate_harness", "generate_eva_driver", "generate_soak", "generate_sim",
           "generate_helper_test", "generate_sensing", "generate_batch", "HELPERS", "FILES", "IO_ROLES", "TOOLS",
           "EXAMPLE_ROLES", "BUILD_DIR", "generate_example",
           "BATCH_LANES", "SIM_NSTATS"]  # fmt: skip

#: role -> file name over ``{name}``: a design's C files (CONTRACT section 3), and the example
#: program with the two build files that build it against the controller's static library
FILES = {"header": "{name}.h", "source": "{name}.c", "isr_header": "{name}_isr.h", "isr_source": "{name}_isr.c",
         "example": "{name}_example.c", "cmake": "CMakeLists.txt", "make": "Makefile"}  # fmt: skip
#: the fixed-rate entry's files: only for a spec with [io]
IO_ROLES = ("isr_header", "isr_source")
#: the example program and its build files: only for a design's target (:attr:`Target.example`)
EXAMPLE_ROLES = ("example", "cmake", "make")
#: where both build files put what they build, under the design's directory (verify ignores it)
BUILD_DIR = "build"
#: role -> file name over ``{name}`` of the tools' files (printed on request, never part of a design)
TOOLS = {"sim": "{name}_sim.c", "harness": "{name}_harness.c", "eva": "{name}_eva.c", "soak": "{name}_soak.c",
         "helpers_test": "{name}_helpers_test.c", "sensing": "{name}_sensing.c", "batch": "{name}_sim_batch.c"}  # fmt: skip

HEADER_TEMPLATE = "c/header.h.jinja"
EXAMPLE_TEMPLATE = "c/example.c.jinja"
CMAKE_TEMPLATE = "c/CMakeLists.txt.jinja"
MAKE_TEMPLATE = "c/Makefile.jinja"
SOURCE_TEMPLATE = "c/source.c.jinja"
SIM_TEMPLATE = "c/sim.c.jinja"
HARNESS_TEMPLATE = "c/harness.c.jinja"
EVA_TEMPLATE = "c/eva_driver.c.jinja"
HELPER_TEST_TEMPLATE = "c/helpers_test.c.jinja"
#: the static math helpers a generated step may define
HELPERS = ("cbrt", "sig", "sign", "clamp")
SOAK_TEMPLATE = "c/soak.c.jinja"
SENSING_TEMPLATE = "c/sensing.c.jinja"
BATCH_TEMPLATE = "c/batch.c.jinja"
#: the widths of the batch entry's blocks, widest first: the runs one block advances together, each a
#: multiple of every vector width in use (2 doubles with SSE2 or NEON, 4 with AVX2, 8 with AVX-512).
#: The widest block the runs left fill is taken (32 measured best on the paper example: the calls of
#: the time alone and the lanes' scalar parts spread over more runs), the narrowest for the rest, so
#: that a batch of a few runs does not pay for 32
BATCH_LANES = (32, 8)
#: the world parameters whose 0 turns off a term that calls libm in every run -- the sensor noise
#: and the test sinusoid: a batch block whose runs all have them 0 runs "quiet" lanes, which hold no
#: such call and so run as vector code (the same values: a term that is off computes nothing)
QUIET_PARAMS = ("noise", "test_amp")
#: the statistics of a run the closed loop keeps (``<name>_stats_add`` in templates/c/sim.c.jinja)
SIM_NSTATS = 10


def _file(role: str, name: str) -> str:
    return (FILES.get(role) or TOOLS[role]).format(name=name)


def generate(ir: StepIR, meta: dict, rules=()) -> dict[str, str]:
    """``<name>.h`` and ``<name>.c``: the controller (CONTRACT section 3); ``rules`` (of
    :mod:`designer.symbolic.rules`) are printed into ``<name>_params_check``."""
    real = ir.dtype
    lit = CPrinter({}, "", real).literal
    ints = {f"in->{i.name}" for i in ir.inputs if i.ctype == "int"}
    param_ref = lambda n: f"params->{n}"
    view = step_view(
        ir,
        printer_for=lambda names: CPrinter(names, f"{ir.name}_", real, int_names=ints),
        real_type=real,
        input_ref=lambda n: f"in->{n}",
        param_ref=param_ref,
        state_ref=lambda n: f"state->{n}",
        copy_ref=lambda n: f"state->{n}",  # the step reads the copies retune validated
    )
    checks = param_checks(ir, rules, CPrinter({}, f"{ir.name}_", real), param_ref)
    common = dict(
        name=ir.name,
        NAME=ir.name.upper(),
        real=real,
        checks=checks,
        fixed=fixed_params(ir, rules),
        rule_docs=rule_texts(rules, [p.name for p in ir.params]),
        config_field=CONFIG_FAULT_FIELD,
        fault_config=FAULT_CONFIG,
        two_pow={k: repr(2.0**k) for k in (-1000, 999, -333, 1000, -999, 333)},  # exact in decimal too
        suffix="f" if real == "float" else "",
        constants=[(c.name, c.value) for c in ir.constants],
        params=[(p.name, lit(p.value), p.doc) for p in ir.params],
        **_fields(ir),
        **view,
    )
    h = render(HEADER_TEMPLATE, preamble=preamble_lines(HEADER_TEMPLATE, meta), **common)
    c = render(SOURCE_TEMPLATE, preamble=preamble_lines(SOURCE_TEMPLATE, meta), **common)
    return {_file("header", ir.name): h, _file("source", ir.name): c}


#: the controller inputs the example program drives, and from what (any other input is held at 0)
_EXAMPLE_INPUTS = {"x": "plant.x", "y": "plant.y", "xd": "xd", "xd_dot": "xd_dot", "xd_ddot": "xd_ddot",
                   "ude_enable": "1"}  # fmt: skip


def generate_example(ir: StepIR, meta: dict, run: ExampleRun, io: bool) -> dict[str, str]:
    """``<name>_example.c``, ``CMakeLists.txt`` and ``Makefile``: a program that steps the
    controller at Ts against the nominal plant of ``run`` (integrated in the program) and prints
    the final error, and the two builds of it (the controller, with [io] its fixed-rate entry, as a
    static library; verify's flags, :data:`designer.util.cc.STRICT`; everything under build/)."""
    name, sc = ir.name, run.world
    states = [(st.name, st.doc) for st in sc.plant_ir.states]
    if [n for n, _ in states] != ["x", "y"]:
        raise ValueError(f"the example integrates the nominal plant x' = y, y' = f + g u + w; got the states {states}")
    mk = lambda names: CPrinter(names, f"{name}_example_", "double")  # noqa: E731
    ctx = parts_context({"ref": sc.reference_ir, "plant_rates": sc.plant_rates_ir},
                        _sim_view(mk, lambda n: f"pp->{n}", lambda n: f"ps->{n}"))  # fmt: skip
    real = ir.dtype
    inputs = []
    for i in ir.inputs:
        source = _EXAMPLE_INPUTS.get(i.name)
        value = ("0" if source is None else source) if i.ctype == "int" else f"({real})({source or '0.0'})"
        inputs.append({"name": i.name, "value": value + ("" if source else "; /* not driven by this example */")})
    lit = CPrinter({}, "", "double").literal
    values = {p.name: p.value for p in sc.world_params}
    ts = values["Ts"]
    # the world's parameters the program reads: the rates' and the start (not the loop's knobs)
    read = {"Ts", "x0", "y0", *sc.plant_rates_ir.used("param")}
    example = render(
        EXAMPLE_TEMPLATE,
        preamble=preamble_lines(EXAMPLE_TEMPLATE, meta),
        name=name,
        world_params=[(p.name, lit(p.value), p.doc) for p in sc.world_params if p.name in read],
        plant_state_fields=states,
        rates_used=set(sc.plant_rates_ir.used("input")),
        inputs=inputs,
        samples=int(round(run.duration / ts)),
        ts_text=f"{ts:g}",
        duration_text=f"{run.duration:g}",
        x0_text=f"{values['x0']:g}",
        y0_text=f"{values['y0']:g}",
        plant_text=run.plant,
        has_reference=run.reference != "0",
        reference_text=run.reference,
        has_disturbance=run.disturbance != "0",
        disturbance_text=run.disturbance,
        **ctx,
    )
    build = dict(name=name, sources=[_file("source", name)] + ([_file("isr_source", name)] if io else []),
                 example=_file("example", name), flags=" ".join(STRICT), build_dir=BUILD_DIR)  # fmt: skip
    return {_file("example", name): example,
            _file("cmake", name): render(CMAKE_TEMPLATE, preamble=preamble_lines(CMAKE_TEMPLATE, meta), **build),
            _file("make", name): render(MAKE_TEMPLATE, preamble=preamble_lines(MAKE_TEMPLATE, meta), **build)}  # fmt: skip


def _fields(ir):
    """The struct fields of the step's states, inputs and outputs: (name, C type, doc)."""
    def ctype(kind):
        return "int" if kind == "int" else ir.dtype

    return dict(
        state_fields=[(st.name, st.doc) for st in ir.states],
        in_fields=[(i.name, ctype(i.ctype), i.doc) for i in ir.inputs],
        out_fields=[(o.name, ctype(ir.output_types.get(o.name)), o.doc) for o in ir.outputs],
    )


def _sim_view(mk, param_ref, state_ref):
    # locals get a suffix: the functions' out-parameters carry the plain names (xd, w_ext, ...)
    return lambda ir: step_view(ir, mk, "double", lambda n: n, param_ref, state_ref, local_ref=lambda n: f"{n}_v")


def _interface(ir):
    real = ir.dtype
    return dict(
        name=ir.name,
        NAME=ir.name.upper(),
        real=real,
        suffix="f" if real == "float" else "",
        **_fields(ir),
    )


def generate_harness(ir, meta) -> dict[str, str]:
    """``<name>_harness.c``: the stdin/stdout test harness (line protocol in the template), from
    the controller's interface alone -- for the sanitizer run and the emulated targets."""
    text = render(HARNESS_TEMPLATE, preamble=preamble_lines(HARNESS_TEMPLATE, meta), **_interface(ir))
    return {_file("harness", ir.name): text}


def generate_helper_test(name: str, meta: dict, helpers, source: str) -> dict[str, str]:
    """``<name>_helpers_test.c``: the controller's source (the file ``source``, ``<name>.c``'s text)
    included, and an exported wrapper for each of its static ``helpers`` (a subset of
    :data:`HELPERS`), for ``designer verify`` to test alone."""
    text = render(HELPER_TEST_TEMPLATE, preamble=preamble_lines(HELPER_TEST_TEMPLATE, meta), name=name,
                  helpers=set(helpers), source=source)  # fmt: skip
    return {_file("helpers_test", name): text}


def generate_eva_driver(ir, meta) -> dict[str, str]:
    """``<name>_eva.c``: the Frama-C EVA analysis driver -- every input over its assumed range
    [-INPUT_MAX, INPUT_MAX] (ude_enable over {0, 1}), every state over its guaranteed range
    [-state_max, state_max], the spec's parameters, one call of ``<name>_step``."""
    text = render(EVA_TEMPLATE, preamble=preamble_lines(EVA_TEMPLATE, meta), **_interface(ir))
    return {_file("eva", ir.name): text}


def generate_sim(scenario: Scenario, ir: StepIR, columns, meta: dict) -> dict[str, str]:
    """``<name>_sim.c``: reference, true plant, lumped w, sensor and [io] maps and the loop
    around ``<name>_step`` (and, with [io], the software-in-the-loop run of the ISR)."""
    name = ir.name
    lit = CPrinter({}, "", "double").literal
    mk = lambda names: CPrinter(names, f"{name}_sim_", "double")  # noqa: E731
    ctx = parts_context(sim_parts(scenario), _sim_view(mk, lambda n: f"pp->{n}", lambda n: f"ps->{n}"))
    terms = _rates_with_time_terms(scenario, mk, ctx)
    text = render(
        SIM_TEMPLATE,
        preamble=preamble_lines(SIM_TEMPLATE, meta),
        name=name,
        NAME=name.upper(),
        io=scenario.io is not None,
        valve=scenario.valve,
        max_delay=scenario.max_delay,
        columns=columns,
        world_params=[(p.name, lit(p.value), p.doc) for p in scenario.world_params],
        plant_state_fields=[(st.name, st.doc) for st in scenario.plant_ir.states],
        lumped_used=set(scenario.lumped_ir.used("input")),
        plant_used=set(scenario.plant_ir.used("input")),
        rates_used=set(scenario.plant_rates_ir.used("input")),
        out_names=[o.name for o in ir.outputs],
        ring=_ring(scenario.max_delay),
        nstats=SIM_NSTATS,
        time_terms=terms,
        **ctx,
    )
    return {_file("sim", name): text}


def _ring(max_delay: int) -> int:
    """The length of a run's delay line: the smallest power of two that holds ``max_delay``
    samples (a slot is k masked by length - 1)."""
    return 1 << max(0, int(max_delay) - 1).bit_length()


def _rates_with_time_terms(scenario: Scenario, mk, ctx) -> list:
    """The plant's rates printed with their subexpressions of the time alone taken out (into
    ``tt->tv<i>``: :class:`~designer.codegen.printer.TimeTerms`), which ``ctx["plant_rates"]`` and
    its outputs then read; returns the terms as ``{"name", "code", "doc"}``."""
    terms = TimeTerms(scenario.t, lambda i: f"tt->tv{i}")

    def printer_for(names):
        printer = mk(names)
        printer.time_terms = terms
        printer.quiet = ("(quiet == 0)", frozenset(QUIET_PARAMS))
        return printer

    view = step_view(scenario.plant_rates_ir, printer_for, "double", lambda n: n, lambda n: f"pp->{n}",
                     lambda n: f"ps->{n}", local_ref=lambda n: f"{n}_v")  # fmt: skip
    ctx["plant_rates"], ctx["plant_rates_out"] = view, output_code(view)
    ctx["helpers"] = sorted(set(ctx["helpers"]) | set(view["helpers"]))
    return [{"name": f"tv{i}", "code": code, "doc": str(expr)} for i, code, expr in terms.lines]


def generate_batch(scenario: Scenario, ir: StepIR, columns, meta: dict) -> dict[str, str]:
    """``<name>_sim_batch.c``: the batch entry of the closed loop, blocks of :data:`BATCH_LANES`
    runs in structure-of-arrays form; it includes ``<name>.c`` and ``<name>_sim.c`` (one
    translation unit, so the step inlines into the lanes), and the engine's library is built
    from it alone."""
    name = ir.name
    real = ir.dtype
    _, state, _, _ = struct_types(ir)
    text = render(
        BATCH_TEMPLATE,
        preamble=preamble_lines(BATCH_TEMPLATE, meta),
        name=name,
        NAME=name.upper(),
        lanes=list(BATCH_LANES),
        source=_file("source", name),
        sim=_file("sim", name),
        columns=columns,
        param_fields=[(p.name, real) for p in ir.params],
        state_fields=[(f, "int" if t is ctypes.c_int else real) for f, t in state._fields_],
        state_size=ctypes.sizeof(state),
        world_fields=[p.name for p in scenario.world_params],
        plant_state_fields=[st.name for st in scenario.plant_ir.states],
        ring=_ring(scenario.max_delay),
        quiet_params=[n for n in QUIET_PARAMS if n in {p.name for p in scenario.world_params}],
        nstats=SIM_NSTATS,
    )
    return {_file("batch", name): text}


ISR_H_TEMPLATE = "c/isr.h.jinja"
ISR_C_TEMPLATE = "c/isr.c.jinja"


def generate_isr(ir: StepIR, meta: dict, io: IoSystems) -> dict[str, str]:
    """``<name>_isr.h``/``.c``: the fixed-rate entry with the [io] scaling and x_d(t)."""
    name = ir.name
    lit = CPrinter({}, "", "double").literal
    mk = lambda names: CPrinter(names, f"{name}_isr_", "double")  # noqa: E731
    parts = {"ref": io.reference_ir, "io_pos": io.position_ir, "io_valve": io.valve_ir}
    common = dict(
        name=name,
        NAME=name.upper(),
        real=ir.dtype,
        ts=repr(io.sample_time),
        vmin=repr(io.valve_volts_min),
        vmax=repr(io.valve_volts_max),
        differentiator=io.differentiator,
        io_params=[(p.name, lit(p.value), p.doc) for p in io.params],
        **parts_context(parts, _sim_view(mk, lambda n: f"pp->{n}", lambda n: n)),
    )
    h = render(ISR_H_TEMPLATE, preamble=preamble_lines(ISR_H_TEMPLATE, meta), **common)
    c = render(ISR_C_TEMPLATE, preamble=preamble_lines(ISR_C_TEMPLATE, meta), **common)
    return {_file("isr_header", name): h, _file("isr_source", name): c}


def generate_soak(scenario: Scenario, ir: StepIR, meta: dict, columns) -> dict[str, str]:
    """``<name>_soak.c``: the long-run driver of benchmarks/soak.py; it includes
    ``<name>_sim.c`` and runs its closed-loop sample, keeping statistics instead of a log."""
    col = {c: i for i, c in enumerate(columns)}
    text = render(SOAK_TEMPLATE, preamble=preamble_lines(SOAK_TEMPLATE, meta), col=col,
                  seed=scenario.seed, **_interface(ir))  # fmt: skip
    return {_file("soak", ir.name): text}


def generate_sensing(ir: StepIR, meta: dict, sim_source: str, io: bool) -> dict[str, str]:
    """``<name>_sensing.c``: the controller open loop on the reference, through the closed-loop
    world's own sensing path; it includes ``sim_source`` (``<name>_sim.c``'s text under a name the
    compiler does not build on its own).  The step must have the output ``y_hat``."""
    if "y_hat" not in [o.name for o in ir.outputs]:
        raise ValueError(f"{ir.name}: the sensing driver needs a differentiator (an output y_hat)")
    text = render(SENSING_TEMPLATE, preamble=preamble_lines(SENSING_TEMPLATE, meta), name=ir.name, sim_source=sim_source,
                  io=io)  # fmt: skip
    return {_file("sensing", ir.name): text}
