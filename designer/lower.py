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

from .model import Model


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

    def used(self, kind):
        """Names of a kind that the body actually reads (only those are copied to locals)."""
        free = set()
        for a in self.body:
            free |= a.expr.free_symbols
        return [s.name for s, k in self.kinds.items() if k == kind and s in free]


def lower(model: Model) -> StepIR:
    body_exprs = []  # (name, symbol, expr, kind, doc)
    for s in model.signals:
        body_exprs.append((s.name, s.symbol, s.expr, "signal", s.doc))
    for st in model.states:
        nxt = st.next if st.next is not None else st.symbol + model.ts * st.rate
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

    for (name, sym, _, kind, doc), red in zip(body_exprs, reduced):
        emit_temps(red)
        body.append(Assign(name, sym, red, kind, doc))

    body = _live(body, {model.signal(o).symbol for o in model.outputs}
                 | {sp.Symbol(f"{st.name}_next", real=True) for st in model.states})

    kinds = {}
    for i in model.inputs:
        kinds[i.symbol] = "input"
    for p in model.params:
        kinds[p.symbol] = "param"
    for st in model.states:
        kinds[st.symbol] = "state"
    for a in body:
        kinds[a.symbol] = "local"

    sig = {s.name: s for s in model.signals}
    outputs = [(o, sig[o].symbol, sig[o].doc) for o in model.outputs]
    updates = [(st.name, sp.Symbol(f"{st.name}_next", real=True)) for st in model.states]
    return StepIR(
        name=model.spec.name,
        dtype=model.spec.dtype,
        inputs=[(i.name, i.ctype, i.doc) for i in model.inputs],
        params=[(p.name, p.value, p.doc) for p in model.params],
        states=[(st.name, st.init, st.doc) for st in model.states],
        constants=sorted(model.parts.constants.items()),
        body=body,
        outputs=outputs,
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
