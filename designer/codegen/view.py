"""What both backends hand their templates: the IR with every expression printed."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Line:
    ctype: str
    name: str
    code: str
    doc: str = ""


def step_view(ir, printer_for, real_type: str, int_type: str, param_ref, state_ref):
    """Print the step body and the init expressions.

    ``printer_for(names)`` makes a printer for a symbol -> text map; ``param_ref(name)`` and
    ``state_ref(name)`` spell a parameter and a state outside the step body (in init).
    """
    local = {sym: sym.name for sym in ir.kinds}
    body_printer = printer_for(local)
    ctypes = {name: (int_type if ctype == "int" else real_type) for name, ctype, _ in ir.inputs}
    used_inputs = set(ir.used("input"))
    inputs = [Line(ctypes[n], n, n) for n, _, _ in ir.inputs if n in used_inputs]
    used_params = set(ir.used("param"))
    params = [Line(real_type, n, param_ref(n)) for n, _, _ in ir.params if n in used_params]
    used_states = set(ir.used("state"))
    states = [Line(real_type, n, state_ref(n)) for n, _, _ in ir.states if n in used_states]
    body = [Line(real_type, a.name, body_printer.code(a.expr), a.doc) for a in ir.body]
    init_names = {sym: param_ref(sym.name) for sym, kind in ir.kinds.items() if kind == "param"}
    init_printer = printer_for(init_names)
    inits = [Line(real_type, n, init_printer.code(e), d) for n, e, d in ir.states]
    return {
        "inputs": inputs,
        "params_used": params,
        "states_used": states,
        "body": body,
        "inits": inits,
        "init_uses_params": any(e.free_symbols for _, e, _ in ir.states),
        "outputs": [Line(real_type, n, sym.name, d) for n, sym, d in ir.outputs],
        "updates": [Line(real_type, n, sym.name) for n, sym in ir.updates],
        "helpers": sorted(body_printer.helpers_used | init_printer.helpers_used),
    }
