"""The controller exactly as one sample executes it: forward Euler, the state clamp, the fault guard.

What the printers and every numeric evaluation of the generated step share (see
:class:`DiscreteSystem`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..ir import OutputField
from ..laws.base import State, signal
from ..symbolic import Bounded, Clamp, Finite, Select, Sig
from ..symbolic.names import FAULT_INPUT, FAULT_NUMERIC
from .controller import Model

__all__ = ["DiscreteSystem", "discrete_system"]


@dataclass
class DiscreteSystem:
    """The controller exactly as one sample executes it: what the printers and every numeric
    evaluation of the generated step share.

    On top of the model's signals: forward Euler for every state with a rate (the step Ts
    distributed over the rate's terms, so that parameter-only coefficients such as Ts/T^2 can be
    computed once); every state clamped to [-state_max, state_max]; and the fault guard.  When an
    input is not finite or beyond ``input_max``, or anything computed from it is not finite,
    ``fault`` is 1 (input) or 2
    (intermediate), ``u`` holds the last valid command (0 before the first), every other real
    output is 0, and no state changes -- so a NaN never reaches u or the state, and the next
    sample with finite inputs recovers by itself.

    ``outputs`` and the states' ``next`` are the values of the normal branch; ``hold`` gives each
    output's value on a fault (the state then keeps its value).  :meth:`select_form` writes the
    same as one expression per output and next state, for evaluators without branches.
    """

    inputs: list  # the model's Input records
    params: list
    states: list  # State records with ``next`` only (the normal branch)
    signals: list
    outputs: list[OutputField]  # normal branch; "fault" last
    output_types: dict  # field -> "real" | "int"
    fault: sp.Symbol
    hold: dict  # field -> value on a fault

    def select_form(self):
        """(outputs, next states) with the guard as Select: ``fault != 0`` picks the hold."""
        outs = [Select(self.fault, self.hold[o.name], o.symbol) if o.name in self.hold else o.symbol
                for o in self.outputs]  # fmt: skip
        nexts = [Select(self.fault, st.symbol, st.next) for st in self.states]
        return outs, nexts


def _by_coefficient(expr, model):
    """A sum regrouped by its parameter-only coefficients: (Ts/T^2) v - (Ts/T^2) z0 becomes
    (Ts/T^2)(v - z0) -- one product per coefficient, each coefficient computed once (lowering)."""
    params = {p.symbol for p in model.params}
    groups = {}
    for term in sp.Add.make_args(expr):
        fixed = [f for f in sp.Mul.make_args(term) if f.free_symbols <= params]
        rest = [f for f in sp.Mul.make_args(term) if not f.free_symbols <= params]
        coef, other = sp.Mul(*fixed), sp.Mul(*rest)
        c, sign = (-coef, -1) if coef.could_extract_minus_sign() else (coef, 1)
        groups.setdefault(c, []).append(sign * other)
    return sp.Add(*[c * sp.Add(*parts) for c, parts in groups.items()])


def _covered(model, outs):
    """The outputs whose non-finiteness another checked output would show anyway.

    If a is b + ... or b * ... (b not in a denominator), IEEE arithmetic makes a non-finite
    whenever b is (inf - inf and 0 * inf are NaN); so testing a covers b, transitively.  Sums,
    products, |b| and the signed powers propagate; clamp, select, sign or a division by b do not."""
    sig = {s.symbol: s for s in model.signals}

    def propagated(e):
        if e.is_Symbol:
            return {e}
        if isinstance(e, (Sig, sp.Abs)):  # sign(b)|b|^a and |b| are infinite or NaN with b
            return propagated(e.args[0])
        if e.is_Add or e.is_Mul:
            out = set()
            for a in e.args:
                if e.is_Mul and a.is_Pow and a.exp.is_negative:
                    continue
                out |= propagated(a)
            return out
        return set()

    covered = set()
    for o in outs:
        if o in sig:
            stack = list(propagated(sig[o].expr) - {o})
            while stack:
                b = stack.pop()
                if b in covered or b not in sig:
                    continue
                covered.add(b)
                stack += list(propagated(sig[b].expr) - {b})
    return covered


def _provably_finite(expr, finite_syms):
    """True when expr is finite whatever the inputs: sums, products and selections of states
    (always finite: only finite values are stored, clamped) and numbers."""
    if expr.is_Number:
        return bool(expr.is_finite)
    if expr.is_Symbol:
        return expr in finite_syms
    if isinstance(expr, Select):
        return _provably_finite(expr.args[1], finite_syms) and _provably_finite(expr.args[2], finite_syms)
    if expr.is_Add or expr.is_Mul:
        return all(_provably_finite(a, finite_syms) for a in expr.args)
    return False


def discrete_system(model: Model) -> DiscreteSystem:
    """The model as one sample executes it (:class:`DiscreteSystem`): forward Euler, the state clamp
    and the fault guard."""
    ts = model.ts
    smax = model.sym("state_max")
    signals = list(model.signals)
    raw_next = []
    for st in model.states:
        nxt = st.next if st.next is not None else st.symbol + _by_coefficient(sp.expand(ts * st.rate), model)
        sig = signal(f"{st.name}_euler", nxt, f"{st.name} at k+1 (forward Euler), before the clamp")
        signals.append(sig)
        raw_next.append(sig.symbol)
    reals = [i.symbol for i in model.inputs if i.ctype == "real"]
    # outputs that cannot be non-finite need no test (w_hat is a state; u_n selects it or 0)
    finite = {st.symbol for st in model.states} | {model.sym("ude_enable")}
    checked = [model.sym(o) for o in model.outputs
               if not _provably_finite(model.expand(model.sym(o), keep=finite), finite)]  # fmt: skip
    covered = _covered(model, checked)
    checked = [c for c in checked if c not in covered]
    # an input beyond input_max is garbage as a NaN is (a spike of 1e6 in xd_ddot would pin the
    # estimator at its clamp): one comparison per real input, false for NaN and infinity alike
    fault = signal(
        "fault",
        Select(Bounded(model.sym("input_max"), *reals), Select(Finite(*checked, *raw_next), 0, FAULT_NUMERIC),
               FAULT_INPUT),
        "0: ok; 1: an input not finite or beyond input_max; 2: non-finite intermediate (u held, state frozen); "
        "3: init refused the parameters or the build (every sample)",
    )  # fmt: skip
    signals.append(fault)
    u_last = sp.Symbol("u_last", real=True)
    states = []
    for st, raw in zip(model.states, raw_next):
        clamped = signal(f"{st.name}_next", Clamp(raw, -smax, smax), f"{st.name} at k+1, within +-state_max")
        signals.append(clamped)
        states.append(State(st.name, st.symbol, st.init, st.doc, next=clamped.symbol))
    states.append(State("u_last", u_last, sp.S.Zero, "last valid u: the output held on a fault", next=model.sym("u")))
    sig = {s.name: s for s in model.signals}
    outputs = [OutputField(o, sig[o].symbol, sig[o].doc) for o in model.outputs]
    outputs.append(OutputField("fault", fault.symbol, fault.doc))
    hold = {o: (u_last if o == "u" else sp.S.Zero) for o in model.outputs}
    return DiscreteSystem(
        inputs=list(model.inputs),
        params=list(model.params),
        states=states,
        signals=signals,
        outputs=outputs,
        output_types={o.name: "int" if o.name == "fault" else "real" for o in outputs},
        fault=fault.symbol,
        hold=hold,
    )
