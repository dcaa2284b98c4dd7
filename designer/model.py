"""The symbolic controller model: plant compensation around a law, one source of truth.

``build_model(spec)`` assembles, in order:

1. the inputs of CONTRACT section 3 (x, y, xd, xd_dot, xd_ddot, ude_enable);
2. the errors ``e1 = x - xd``, ``e2 = y - xd_dot`` (section II);
3. the law's signals and states (``tau``, and ``sigma``/``w_hat`` where the law has them);
4. the nominal compensation (2): ``u_raw = -(f - tau - xd_ddot)/g``;
5. the actuator saturation ``u = Clamp(u_raw, u_min, u_max)`` when [actuator] is given.

The checks read these expressions; the lowering turns the very same ones into the discrete
step that both printers emit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .laws import LAWS
from .laws.base import LawContext, LawParts, Param, Signal, State, signal
from .spec import Spec
from .symbolic import Clamp, Finite, Select, Sig


@dataclass(frozen=True)
class Input:
    name: str
    symbol: sp.Symbol
    ctype: str  # "real" or "int"
    doc: str


INPUTS = (
    ("x", "real", "measured position"),
    ("y", "real", "measured velocity"),
    ("xd", "real", "reference x_d"),
    ("xd_dot", "real", "first derivative of x_d"),
    ("xd_ddot", "real", "second derivative of x_d"),
    ("ude_enable", "int", "0: u_n = 0 (estimator off); other values: u_n = -w_hat"),
)

#: output fields every controller has, in this order (CONTRACT section 3 first)
BASE_OUTPUTS = ("u", "sigma", "w_hat", "e1", "e2", "u_raw")
#: fault codes of the output field ``fault`` (0: none)
FAULT_INPUT = 1  # a non-finite input: x, y, xd, xd_dot or xd_ddot is NaN or infinite
FAULT_NUMERIC = 2  # a non-finite intermediate: an output or a next state would be NaN or infinite


@dataclass
class Model:
    spec: Spec
    law: object
    parts: LawParts
    inputs: list[Input]
    params: list[Param]
    states: list[State]
    signals: list[Signal]
    outputs: list[str]
    ts: sp.Symbol
    e1: sp.Symbol
    e2: sp.Symbol
    _by_name: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self._by_name = {s.name: s for s in self.signals}

    def signal(self, name) -> Signal:
        return self._by_name[name]

    def sym(self, name) -> sp.Symbol:
        for coll in (self.inputs, self.params, self.states, self.signals):
            for item in coll:
                if item.name == name:
                    return item.symbol
        raise KeyError(name)

    def expand(self, expr, keep=()):
        """Substitute signal definitions into ``expr`` until only inputs, params, states and
        the symbols in ``keep`` remain."""
        keep = set(keep)
        subs = {}
        for s in self.signals:
            if s.symbol in keep:
                continue
            subs[s.symbol] = s.expr.xreplace(subs)
        return sp.sympify(expr).xreplace(subs)

    @property
    def param_values(self) -> dict:
        return {p.symbol: p.value for p in self.params}

    def plant_fg(self):
        return self.spec.plant.f, self.spec.plant.g


def _topological(signals):
    """Signals in an order where each comes after the signals it reads, otherwise as given.

    A law may read a signal the model defines after it (the paper estimator's input reads the
    applied u); the printed step must still compute u first.
    """
    by_sym = {s.symbol: s for s in signals}
    done, out = set(), []

    def visit(s, path=()):
        if s.symbol in done:
            return
        if s.symbol in path:
            raise ValueError(f"algebraic loop through the signal {s.name}")
        for dep in sorted(s.expr.free_symbols & set(by_sym), key=lambda d: signals.index(by_sym[d])):
            visit(by_sym[dep], path + (s.symbol,))
        done.add(s.symbol)
        out.append(s)

    for s in signals:
        visit(s)
    return out


def _differentiator(d, x):
    """Levant's robust exact differentiator, first order, defined symbolically like the laws:

        z0' = -lambda1 L^(1/2) |z0 - x|^(1/2) sign(z0 - x) + z1,   z1' = -lambda0 L sign(z0 - x)

    z1 is the velocity estimate y_hat.  It is exact after a finite time for |x''| <= L; forward
    Euler at Ts leaves z1 within about lambda0 L Ts of x'.  A first-sample flag starts z0 at the
    measured x (and z1 at 0), so the estimate does not begin with a jump from z0 = 0.
    """
    L = sp.Symbol("dif_L", positive=True)
    l1, l0 = sp.Symbol("dif_lambda1", positive=True), sp.Symbol("dif_lambda0", positive=True)
    z0, z1 = sp.Symbol("zd0", real=True), sp.Symbol("zd1", real=True)
    first = sp.Symbol("zd_first", real=True)
    err = signal("zd_err", Select(first, 0, z0 - x), "differentiator error z0 - x (0 on the first sample)")
    z0_rate = -l1 * sp.sqrt(L) * Sig(err.symbol, sp.Rational(1, 2)) + z1
    z1_rate = -l0 * L * sp.sign(err.symbol)
    ts = sp.Symbol("Ts", positive=True)
    states = [
        State("zd0", z0, sp.S.Zero, "differentiator: position estimate z0",
              next=Select(first, x, z0 + ts * z0_rate)),
        State("zd1", z1, sp.S.Zero, "differentiator: velocity estimate z1", next=Select(first, 0, z1 + ts * z1_rate)),
        State("zd_first", first, sp.S.One, "1 until the first sample has initialised z0", next=sp.S.Zero),
    ]  # fmt: skip
    params = [
        Param("dif_L", L, d.L, "differentiator: bound L of |x''|, m/s^2"),
        Param("dif_lambda1", l1, d.lambda1, "differentiator gain lambda1"),
        Param("dif_lambda0", l0, d.lambda0, "differentiator gain lambda0"),
    ]
    y_hat = signal("y_hat", Select(first, 0, z1), "velocity estimate of the differentiator")
    return states, params, [err, y_hat]


def law_model(spec: Spec) -> Model:
    """The design the law's theory is about: the same spec with an exact velocity (a
    [differentiator] is checked on its own).  Checks and the frequency analysis read this one."""
    import dataclasses

    return build_model(dataclasses.replace(spec, differentiator=None) if spec.differentiator else spec)


def build_model(spec: Spec) -> Model:
    law = LAWS[spec.law]
    inputs = [Input(n, sp.Symbol(n, real=True), c, d) for n, c, d in INPUTS]
    ins = {i.name: i.symbol for i in inputs}
    dif_states, dif_params, dif_signals = [], [], []
    y_used = ins["y"]
    if spec.differentiator is not None:
        dif_states, dif_params, dif_signals = _differentiator(spec.differentiator, ins["x"])
        y_used = dif_signals[-1].symbol  # y_hat: the law never sees the measured y
    e1 = signal("e1", ins["x"] - ins["xd"], "position error e1 = x - x_d")
    e2 = signal("e2", y_used - ins["xd_dot"], "velocity error e2 = y - dx_d/dt" if y_used is ins["y"]
                else "velocity error e2 = y_hat - dx_d/dt (differentiator)")  # fmt: skip
    act = spec.actuator
    f, g = spec.plant.f.subs(ins["y"], y_used), spec.plant.g.subs(ins["y"], y_used)
    ctx = LawContext(spec, e1.symbol, e2.symbol, ins["x"], y_used, ins["xd_ddot"], ins["ude_enable"],
                     f, g, sp.Symbol("u", real=True), sp.Symbol("u_raw", real=True),
                     act is not None, act is not None and act.anti_windup)  # fmt: skip
    parts = law.build(ctx)
    names = {s.name for s in parts.signals}
    signals = dif_signals + [e1, e2]
    if "sigma" not in names:
        signals.append(signal("sigma", 0, "sliding variable (this law has none)"))
    if "w_hat" not in names:
        signals.append(signal("w_hat", 0, "disturbance estimate (this law has none)"))
    signals += parts.signals
    tau = next(s.symbol for s in signals if s.name == "tau")
    signals.append(signal("u_raw", -(f - tau - ins["xd_ddot"]) / g, "nominal compensation (2) before saturation"))
    ts = sp.Symbol("Ts", positive=True)
    params = [Param("Ts", ts, spec.sample_time, "sample time Ts of the forward-Euler step, s")]
    params += parts.params + dif_params
    u_raw = signals[-1].symbol
    if spec.actuator is not None:
        lo, hi = sp.Symbol("u_min", real=True), sp.Symbol("u_max", real=True)
        params += [
            Param("u_min", lo, spec.actuator.u_min, "lower actuator limit"),
            Param("u_max", hi, spec.actuator.u_max, "upper actuator limit"),
        ]
        signals.append(signal("u", Clamp(u_raw, lo, hi), "actuator command after saturation"))
    else:
        signals.append(signal("u", u_raw, "actuator command (no [actuator] limits)"))
    for pname, val in spec.plant.params.items():
        params.append(Param(pname, spec.plant.symbols[pname], val, "nominal plant parameter"))
    params.append(Param("state_max", sp.Symbol("state_max", positive=True), spec.limits.state_max,
                        "every state is kept within [-state_max, state_max]"))  # fmt: skip
    outputs = list(BASE_OUTPUTS) + [o for o in parts.outputs if o not in BASE_OUTPUTS]
    if dif_states:
        outputs.append("y_hat")
    signals = _topological(signals)
    return Model(
        spec=spec,
        law=law,
        parts=parts,
        inputs=inputs,
        params=params,
        states=dif_states + list(parts.states),
        signals=signals,
        outputs=outputs,
        ts=ts,
        e1=e1.symbol,
        e2=e2.symbol,
    )


@dataclass
class DiscreteSystem:
    """The controller exactly as one sample executes it: what the printers and every numeric
    evaluation of the generated step share.

    On top of the model's signals: forward Euler for every state with a rate (the step Ts
    distributed over the rate's terms, so that parameter-only coefficients such as Ts/T^2 can be
    computed once); every state clamped to [-state_max, state_max]; and the fault guard.  When an
    input or anything computed from it is not finite, ``fault`` is 1 (input) or 2
    (intermediate), ``u`` holds the last valid command (0 before the first), every other real
    output is 0, and no state changes -- so a NaN never reaches u or the state, and the next
    sample with finite inputs recovers by itself.

    ``outputs`` and the states' ``next`` are the values of the normal branch; ``hold`` gives each
    output's value on a fault (the state then keeps its value).  :meth:`select_form` writes the
    same as one expression per output and next state, for evaluators without branches.
    """

    inputs: list  # (name, symbol, ctype, doc)
    params: list
    states: list  # State records with ``next`` only (the normal branch)
    signals: list
    outputs: list  # (field, symbol, doc), normal branch; "fault" last
    output_types: dict  # field -> "real" | "int"
    fault: sp.Symbol
    hold: dict  # field -> value on a fault

    def select_form(self):
        """(outputs, next states) with the guard as Select: ``fault != 0`` picks the hold."""
        outs = [Select(self.fault, self.hold[o], sym) if o in self.hold else sym for o, sym, _ in self.outputs]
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
    fault = signal(
        "fault",
        Select(Finite(*reals), Select(Finite(*checked, *raw_next), 0, FAULT_NUMERIC), FAULT_INPUT),
        "0: ok; 1: non-finite input; 2: non-finite intermediate (u held, state frozen)",
    )
    signals.append(fault)
    u_last = sp.Symbol("u_last", real=True)
    states = []
    for st, raw in zip(model.states, raw_next):
        clamped = signal(f"{st.name}_next", Clamp(raw, -smax, smax), f"{st.name} at k+1, within +-state_max")
        signals.append(clamped)
        states.append(State(st.name, st.symbol, st.init, st.doc, next=clamped.symbol))
    states.append(State("u_last", u_last, sp.S.Zero, "last valid u: the output held on a fault", next=model.sym("u")))
    sig = {s.name: s for s in model.signals}
    outputs = [(o, sig[o].symbol, sig[o].doc) for o in model.outputs]
    outputs.append(("fault", fault.symbol, fault.doc))
    hold = {o: (u_last if o == "u" else sp.S.Zero) for o in model.outputs}
    return DiscreteSystem(
        inputs=[(i.name, i.symbol, i.ctype, i.doc) for i in model.inputs],
        params=list(model.params),
        states=states,
        signals=signals,
        outputs=outputs,
        output_types={o: "int" if o == "fault" else "real" for o, _, _ in outputs},
        fault=fault.symbol,
        hold=hold,
    )
