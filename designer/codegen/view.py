"""What both backends hand their templates: the IR with every expression printed."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Line:
    ctype: str
    name: str
    code: str
    doc: str = ""


def step_view(ir, printer_for, real_type: str, input_ref, param_ref, state_ref, local_ref=lambda n: n):
    """Print the step body and the init expressions.

    ``printer_for(names)`` makes a printer for a symbol -> text map; ``input_ref``,
    ``param_ref`` and ``state_ref`` spell an input, a parameter and a state.  They are read
    in place rather than copied into locals, so no local can shadow a library function
    (``gamma``, ``y0`` ... are GCC built-ins).
    """
    derived_ref = state_ref  # derived values live beside the state, computed by init
    ref = {"input": input_ref, "param": param_ref, "state": state_ref, "local": local_ref, "derived": derived_ref}
    names = {sym: ref[kind](sym.name) for sym, kind in ir.kinds.items()}
    body_printer = printer_for(names)
    body = [Line(real_type, local_ref(a.name), body_printer.code(a.expr), a.doc) for a in ir.body]
    init_names = {sym: param_ref(sym.name) for sym, kind in ir.kinds.items() if kind == "param"}
    init_printer = printer_for(init_names)
    inits = [Line(real_type, n, init_printer.code(e), d) for n, e, d in ir.states]
    derived = [Line(real_type, n, init_printer.code(e), f"= {e}, computed by init and retune")
               for n, _, e in ir.derived]  # fmt: skip
    guard = None
    if ir.guard is not None:
        fsym, hold = ir.guard
        guard = {"fault": names[fsym], "zero": body_printer.literal(0.0),
                 "hold": {o: body_printer.code(e) for o, e in hold.items()} | {"fault": names[fsym]}}  # fmt: skip
    return {
        "guard": guard,
        "body": body,
        "inits": inits,
        "derived": derived,
        "init_uses_params": any(e.free_symbols for _, e, _ in ir.states) or bool(derived),
        "uses_params": bool(ir.used("param")),
        "inputs_used": set(ir.used("input")),
        "uses_state": bool(ir.used("state")) or bool(ir.updates),
        "outputs": [Line("int" if ir.output_types.get(n) == "int" else real_type, n, names[sym], d)
                    for n, sym, d in ir.outputs],  # fmt: skip
        "updates": [Line(real_type, n, names[sym]) for n, sym in ir.updates],
        "helpers": sorted(body_printer.helpers_used | init_printer.helpers_used),
    }


def output_code(view) -> dict[str, str]:
    """{output name: printed expression}: the templates inline a part's outputs where used."""
    return {line.name: line.code for line in view["outputs"]}


def parts_context(parts: dict, view_of) -> dict:
    """Template context for several IRs printed alike: for each key its view and ``<key>_out``
    (:func:`output_code`), and ``helpers``, the union of the math helpers they call."""
    ctx = {}
    for key, ir in parts.items():
        ctx[key] = v = view_of(ir)
        ctx[f"{key}_out"] = output_code(v)
    ctx["helpers"] = sorted(set().union(*[ctx[k]["helpers"] for k in parts]))
    return ctx


def sim_parts(scenario) -> dict:
    """The simulated world's IRs, keyed by their names in both sim templates."""
    parts = {"ref": scenario.reference_ir, "observe": scenario.observe_ir, "plant": scenario.plant_ir,
             "plant_rates": scenario.plant_rates_ir, "lumped": scenario.lumped_ir}  # fmt: skip
    if scenario.io is not None:
        parts |= {"sensor": scenario.sensor_ir, "io_pos": scenario.io.position_ir}
    if scenario.valve:
        parts["io_valve"] = scenario.io.valve_ir
    return parts
