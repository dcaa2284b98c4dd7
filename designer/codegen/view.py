"""What both backends hand their templates: the IR with every expression printed."""

from __future__ import annotations

from dataclasses import dataclass

from ..symbolic.rules import OrderRule, ValueRule


@dataclass
class Line:
    ctype: str
    name: str
    code: str
    doc: str = ""


def step_view(ir, printer_for, real_type: str, input_ref, param_ref, state_ref, local_ref=lambda n: n, copy_ref=None):
    """Print the step body and the init expressions.

    ``printer_for(names)`` makes a printer for a symbol -> text map; ``input_ref``,
    ``param_ref`` and ``state_ref`` spell an input, a parameter and a state.  They are read
    in place rather than copied into locals, so no local can shadow a library function
    (``gamma``, ``y0`` ... are GCC built-ins).  With ``copy_ref`` (the controller) the body reads
    each parameter from its validated copy in the state (``copy_ref`` spells it), which retune
    writes only for parameters that pass their rules (:func:`param_checks`): a refused value
    never reaches the step; ``copies`` then lists them (the copy, and the parameter it is of).
    """
    derived_ref = state_ref  # derived values live beside the state, computed by init
    body_param_ref = param_ref if copy_ref is None else copy_ref
    ref = {"input": input_ref, "param": body_param_ref, "state": state_ref, "local": local_ref, "derived": derived_ref}
    names = {sym: ref[kind](sym.name) for sym, kind in ir.kinds.items()}
    body_printer = printer_for(names)
    body = [Line(real_type, local_ref(a.name), body_printer.code(a.expr), a.doc) for a in ir.body]
    init_names = {sym: param_ref(sym.name) for sym, kind in ir.kinds.items() if kind == "param"}
    init_printer = printer_for(init_names)
    inits = [Line(real_type, st.name, init_printer.code(st.init), st.doc) for st in ir.states]
    derived = [Line(real_type, d.name, init_printer.code(d.expr), f"= {d.expr}, computed by init and retune")
               for d in ir.derived]  # fmt: skip
    guard = None if ir.guard is None else _guard_view(ir.guard, names, body_printer)
    copies = [] if copy_ref is None else [Line(real_type, p.name, param_ref(p.name), p.doc) for p in ir.params]
    return {
        "guard": guard,
        "copies": copies,
        "body": body,
        "inits": inits,
        "derived": derived,
        "init_uses_params": any(st.init.free_symbols for st in ir.states) or bool(derived),
        # the body reads the parameters themselves, or (copy_ref) their copies in the state
        "uses_params": copy_ref is None and bool(ir.used("param")),
        "inputs_used": set(ir.used("input")),
        "uses_state": bool(ir.used("state")) or bool(ir.updates) or (copy_ref is not None and bool(ir.used("param"))),
        "outputs": _output_lines(ir, names, real_type),
        "updates": [Line(real_type, u.state, names[u.symbol]) for u in ir.updates],
        "helpers": sorted(body_printer.helpers_used | init_printer.helpers_used),
    }


def _guard_view(guard, names: dict, printer) -> dict:
    """The fault guard printed: the fault flag, a zero, and each output's held value."""
    fault = names[guard.fault]
    return {"fault": fault, "zero": printer.literal(0.0),
            "hold": {o: printer.code(e) for o, e in guard.hold.items()} | {"fault": fault}}  # fmt: skip


def _output_lines(ir, names: dict, real_type: str) -> list[Line]:
    """The outputs, each of its own type (an ``int`` output, or the real type)."""
    return [Line("int" if ir.output_types.get(o.name) == "int" else real_type, o.name, names[o.symbol], o.doc)
            for o in ir.outputs]  # fmt: skip


def param_checks(ir, rules, printer, param_ref) -> list[dict]:
    """The parameters' rules printed (``rules``: :mod:`designer.symbolic.rules` records; a parameter
    without one is held to be finite), for ``<name>_params_check``: in field order, each
    ``{"index": its field's number (1: the first field of <name>_params_t), "name", "test": the
    printed condition, "doc": the rule in words}``; an order rule (u_min < u_max) is numbered by
    its upper parameter and follows that parameter's own rule."""
    index = {p.name: i for i, p in enumerate(ir.params, start=1)}
    named = {r.name: r for r in rules if isinstance(r, ValueRule)}
    ordered = [r for r in rules if isinstance(r, OrderRule)]
    unknown = sorted(({*named} | {n for r in ordered for n in (r.lo, r.hi)}) - set(index))
    if unknown:
        raise ValueError(f"rules for {', '.join(unknown)}, which are no parameters of {ir.name}")
    out = []
    for p in ir.params:
        r = named.get(p.name, ValueRule(p.name))
        out.append({"index": index[p.name], "name": p.name, "test": _value_test(r, param_ref(p.name), printer),
                    "doc": r.describe()})  # fmt: skip
    for r in ordered:
        out.append({"index": index[r.hi], "name": r.hi, "test": f"({param_ref(r.lo)} < {param_ref(r.hi)})",
                    "doc": r.describe()})  # fmt: skip
    return sorted(out, key=lambda c: c["index"])  # stable: a parameter's own rule before an order on it


def fixed_params(ir, rules) -> list[dict]:
    """The parameters fixed after init (``Ts``): ``{"index", "name"}`` in field order; a retune with
    another value than its copy in the state is refused."""
    fixed = {r.name for r in rules if isinstance(r, ValueRule) and r.fixed}
    return [{"index": i, "name": p.name} for i, p in enumerate(ir.params, start=1) if p.name in fixed]


def _value_test(rule: ValueRule, ref: str, printer) -> str:
    """``rule`` on the printed value ``ref``: finite (a NaN fails every comparison but the finite
    test holds it out explicitly), then each bound."""
    lit = printer.literal
    tests = [printer.all_finite([ref])]
    for op, bound in ((">", rule.gt), ("<", rule.lt), (">=", rule.ge), ("<=", rule.le)):
        if bound is not None:
            tests.append(f"({ref} {op} {lit(bound)})")
    if rule.magnitude is not None:
        lo, hi = rule.magnitude
        mag = printer.call("fabs", ref)
        within = "(" + printer.conjunction([f"({mag} >= {lit(lo)})", f"({mag} <= {lit(hi)})"]) + ")"
        tests.append("(" + printer.disjunction([f"({ref} == {lit(0.0)})", within]) + ")" if rule.zero else within)
    return printer.conjunction(tests)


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
