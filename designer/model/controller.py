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

import dataclasses
from dataclasses import dataclass, field

import sympy as sp

from ..laws import LAWS, Law
from ..laws.base import LawContext, LawParts, Param, Signal, State, signal
from ..laws import differentiator as estimators
from ..spec import Spec
from ..spec.units import derived_units, gain_unit
from ..symbolic import Clamp
from ..symbolic.names import BASE_OUTPUTS, INPUTS


@dataclass(frozen=True)
class Input:
    name: str
    symbol: sp.Symbol
    ctype: str  # "real" or "int"
    doc: str


@dataclass
class Model:
    """The symbolic controller of one spec: inputs, parameters, states and signals in order.

    The one intermediate form every backend prints from (``designer.lowering`` turns it into the
    step's operations); :attr:`designer.api.Design.model` builds it.

    Attributes
    ----------
    spec : designer.spec.Spec
        The spec it was built from.
    law : designer.laws.Law
        The law's knowledge (its gains, its rules, its parts).
    parts : LawParts
        The law's expressions: sigma, u_eq, u_n, w_hat, tau, u, ...
    inputs, params, states, signals : list
        The step's arguments, run-time parameters, states and computed signals, in the order the
        printers lay them out (each with its name, sympy symbol and C type or value).
    outputs : list of str
        The names of the step's outputs.
    ts, e1, e2 : sympy.Symbol
        The sample time and the tracking errors.
    """

    spec: Spec
    law: Law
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
        """The signal called ``name`` (KeyError otherwise)."""
        return self._by_name[name]

    def sym(self, name) -> sp.Symbol:
        """The sympy symbol of the input, parameter, state or signal called ``name``."""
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
        """Each run-time parameter's symbol -> its value in the spec."""
        return {p.symbol: p.value for p in self.params}

    @property
    def gain_record(self):
        """The spec's gains as the law's record (:meth:`designer.laws.Law.gain_record`): ``.rho``, ``.T``."""
        return self.law.gain_record(self.spec.gains)

    def structure(self) -> str:
        """The design's structure, without its numbers: the law with its structural gains (all of
        them for a law that declares none), the plant expressions and its parameters' signs, the
        actuator and the differentiator.  Results derived from the structure alone may be cached
        under it."""
        spec = self.spec
        keys = getattr(self.law, "structural", None)
        gains = {k: spec.gains[k] for k in keys} if keys else dict(spec.gains)
        signs = sorted((n, "+" if v > 0 else "-" if v < 0 else "0") for n, v in spec.plant.params.items())
        act = spec.actuator
        return repr((spec.law, sorted(gains.items()), sp.srepr(spec.plant.f), sp.srepr(spec.plant.g), signs,
                     act is not None, act is not None and act.anti_windup,
                     spec.differentiator.kind if spec.differentiator is not None else None))

    def plant_fg(self):
        """The nominal plant's (f, g) as sympy expressions of x, y and its parameters."""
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


def law_model(spec: Spec) -> Model:
    """The design the law's theory is about: the same spec with an exact velocity (a
    [differentiator] is checked on its own).  Checks and the frequency analysis read this one."""
    return build_model(dataclasses.replace(spec, differentiator=None) if spec.differentiator else spec)


def build_model(spec: Spec) -> Model:
    law = LAWS[spec.law]
    inputs = [Input(n, sp.Symbol(n, real=True), c, d) for n, c, d in INPUTS]
    ins = {i.name: i.symbol for i in inputs}
    dif_states, dif_params, dif_signals = [], [], []
    y_used = ins["y"]
    if spec.differentiator is not None:
        d = spec.differentiator
        dif_states, dif_params, dif_signals = estimators.build(d.kind, d.values, ins["x"])
        y_used = dif_signals[-1].symbol  # y_hat: the law never sees the measured y
    e1 = signal("e1", ins["x"] - ins["xd"], "position error e1 = x - x_d")
    e2 = signal("e2", y_used - ins["xd_dot"], "velocity error e2 = y - dx_d/dt" if y_used is ins["y"]
                else "velocity error e2 = y_hat - dx_d/dt (differentiator)")  # fmt: skip
    act = spec.actuator
    f, g = spec.plant.f.subs(ins["y"], y_used), spec.plant.g.subs(ins["y"], y_used)
    ctx = LawContext(e1.symbol, e2.symbol, ins["x"], y_used, ins["xd_ddot"], ins["ude_enable"],
                     f, g, sp.Symbol("u", real=True), sp.Symbol("u_raw", real=True),
                     act is not None, act is not None and act.anti_windup)  # fmt: skip
    parts = law.build(ctx, spec.gains)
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
    params.append(Param("input_max", sp.Symbol("input_max", positive=True), spec.limits.input_max,
                        "an input beyond [-input_max, input_max] is a fault (1), as a NaN is"))  # fmt: skip
    params = _with_units(params, spec.units, law.gain_units)
    inputs = _signals_with_units(inputs, spec.units)
    signals = _signals_with_units(signals, spec.units)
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


def _with_units(params, units: dict, gain_units: dict):
    """Each parameter's doc with its unit from ``[units]`` (the actuator limits: u's; a gain: the
    unit its law declares, :attr:`designer.laws.Law.gain_units`, in the spec's units), for the
    header's comments and the FMU; a parameter without one is left as it is."""
    if not units:
        return params
    derived = derived_units(units)
    out = []
    for p in params:
        if p.doc == "nominal plant parameter":
            unit = units.get(p.name)
        elif p.name in ("u_min", "u_max"):
            unit = derived.get(p.name)
        else:
            unit = units.get(p.name) or (gain_unit(gain_units[p.name], units) if p.name in gain_units else None)
            if unit and p.doc.endswith(f", {unit}"):  # the law's doc names it already ("..., s")
                unit = None
        out.append(dataclasses.replace(p, doc=f"{p.doc} [{unit}]") if unit else p)
    return out


def _signals_with_units(items, units: dict):
    """The inputs' or signals' docs with the units that follow from ``[units]``
    (:func:`designer.spec.units.derived_units`: e2 and y in x/s, tau, u_n, w_hat in x/s^2, ...)."""
    derived = derived_units(units)
    return [dataclasses.replace(i, doc=f"{i.doc} [{derived[i.name]}]") if i.name in derived else i for i in items]
