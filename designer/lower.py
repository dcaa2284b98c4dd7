"""Lowering: the symbolic model becomes one discrete-time step, the form both printers read.

The step follows CONTRACT section 3's timing: at sample k every output is a function of the
state at k and the inputs at k; then each state advances by one forward-Euler step,
``z[k+1] = z[k] + Ts * rate(k)`` (states that are already discrete take their ``next``).
The result is a flat, ordered list of assignments -- named signals in the paper's symbols,
common sub-expressions shared as ``cse<i>`` temporaries, and the next states -- over four
kinds of names: inputs, params, states and locals.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp



@dataclass(frozen=True)
class Assign:
    name: str
    symbol: sp.Symbol
    expr: sp.Expr
    kind: str  # "signal" | "temp" | "next"
    doc: str = ""


@dataclass
class StepIR:
    name: str
    dtype: str  # "double" | "float"
    inputs: list  # (name, ctype, doc)
    params: list  # (name, value, doc)
    states: list  # (name, init expr over params, doc)
    constants: list  # (name, int value) -- structural #defines
    body: list[Assign]
    outputs: list  # (field name, local symbol, doc)
    updates: list  # (state name, local symbol of the next value)
    kinds: dict = field(default_factory=dict)  # sympy Symbol -> "input" | "param" | "state" | "local"
    output_types: dict = field(default_factory=dict)  # output field -> "real" | "int" (default real)

    def used(self, kind):
        """Names of a kind that the body actually reads (only those are copied to locals)."""
        free = set()
        for a in self.body:
            free |= a.expr.free_symbols
        return [s.name for s, k in self.kinds.items() if k == kind and s in free]


def lower(model) -> StepIR:
    """The controller model as one discrete step (its :func:`~designer.model.discrete_system`)."""
    from .model import discrete_system

    ds = discrete_system(model)
    ir = lower_system(
        name=model.spec.name,
        dtype=model.spec.dtype,
        inputs=ds.inputs,
        params=ds.params,
        states=ds.states,
        signals=ds.signals,
        outputs=ds.outputs,
        constants=sorted(model.parts.constants.items()) + [("INPUT_MAX", model.spec.limits.input_max)],
        ts=model.ts,
    )
    ir.output_types = ds.output_types
    return ir


def lower_system(name, dtype, inputs, params, states, signals, outputs, constants, ts, advance=True) -> StepIR:
    """Any system of named signals and states (the controller, or a simulated plant) as one step.

    ``inputs`` are ``(name, symbol, ctype, doc)``; ``params``, ``states``, ``signals`` are the
    :mod:`designer.laws.base` records; ``outputs`` are ``(field, symbol, doc)``.  With
    ``advance=False`` the states are only read (an observation of the state), never updated.
    """
    body_exprs = []  # (name, symbol, expr, kind, doc)
    for s in signals:
        body_exprs.append((s.name, s.symbol, s.expr, "signal", s.doc))
    for st in (states if advance else []):
        nxt = st.next if st.next is not None else st.symbol + ts * st.rate
        sym = sp.Symbol(f"{st.name}_next", real=True)
        body_exprs.append((sym.name, sym, nxt, "next", f"{st.name} at k+1"))

    exprs = [e for _, _, e, _, _ in body_exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("cse", real=True), order="canonical")
    temp_deps = {t: e for t, e in temps}
    emitted = set()
    body = []

    def emit_temps(expr):
        for sym in sorted(expr.free_symbols & set(temp_deps) - emitted, key=_temp_index):
            emit_temps(temp_deps[sym])
            if sym not in emitted:
                emitted.add(sym)
                body.append(Assign(sym.name, sym, temp_deps[sym], "temp"))

    for (aname, sym, _, kind, doc), red in zip(body_exprs, reduced):
        emit_temps(red)
        body.append(Assign(aname, sym, red, kind, doc))

    updates = [(st.name, sp.Symbol(f"{st.name}_next", real=True)) for st in states] if advance else []
    body = _live(body, {sym for _, sym, _ in outputs} | {sym for _, sym in updates})

    kinds = {}
    for _, sym, _, _ in inputs:
        kinds[sym] = "input"
    for p in params:
        kinds[p.symbol] = "param"
    for st in states:
        kinds[st.symbol] = "state"
    for a in body:
        kinds[a.symbol] = "local"
    return StepIR(
        name=name,
        dtype=dtype,
        inputs=[(n, c, d) for n, _, c, d in inputs],
        params=[(p.name, p.value, p.doc) for p in params],
        states=[(st.name, st.init, st.doc) for st in states] if advance else [],
        constants=list(constants),
        body=body,
        outputs=list(outputs),
        updates=updates,
        kinds=kinds,
    )


def _live(body, roots):
    """Drop assignments nothing reads (an unused local would also be a compiler warning)."""
    needed = set(roots)
    keep = []
    for a in reversed(body):
        if a.symbol in needed:
            keep.append(a)
            needed |= a.expr.free_symbols
    return list(reversed(keep))


def _temp_index(sym):
    return int(sym.name[3:])
