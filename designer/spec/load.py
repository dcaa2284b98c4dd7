"""Loading and validating a design spec (CONTRACT section 1).

The spec is TOML, read with :mod:`tomllib`.  Validation is complete before anything else runs:
every value is type- and range-checked, every table rejects unknown keys, and the plant
expressions are parsed by :mod:`designer.expr`.  Any failure is a :class:`~designer.errors.SpecError`
naming the dotted key.
"""

from __future__ import annotations

import copy
import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from .._version import __version__
from ..errors import SpecError, SpecErrors
from ..laws import LAWS
from ..laws.base import GAIN_MAX, GAIN_MIN
from ..laws.differentiator import KEYS as DIFFERENTIATOR_KEYS
from ..laws.differentiator import KINDS as DIFFERENTIATOR_KINDS
from ..laws.differentiator import high_gain_euler
from ..plants import parse_pneumatic
from ..plants.pneumatic import integrable, parameter_bounds
from ..symbolic import Step
from ..symbolic.c_library import SYSTEM_HEADERS
from ..symbolic.names import C_HEADERS, C_KEYWORDS
from ..util.toml_table import Table, check_number
from .analysis import AnalysisSpec, RequirementsSpec, parse_analysis, parse_requirements, scenario_frequencies
from .custom import parse_custom
from .expressions import parse_expression, vocabulary
from .fit import FitSpec, parse_fit
from .names import check_own_identifier, check_param_name
from .source import MAX_SPEC_BYTES, parse_toml, read_spec_bytes
from .tune import TuneSpec, parse_tune
from .uncertainty import UncertaintySpec, parse_uncertainty, refuse_outside_domain, refuse_vanishing_gain
from .units import parse_units

MAX_NAME_LEN = 24
#: parameters of a plant table: every check, the lowering and the generated struct carry each one
#: (9000 of them, well within the spec's size limit, made check take two minutes)
MAX_PLANT_PARAMS = 64
#: the shortest sample time (1 GHz): the documented range of Ts is [MIN_SAMPLE_TIME, MAX_SAMPLE_TIME] s
MIN_SAMPLE_TIME = 1e-9
#: the longest sample time of a real-time loop (also what a run-time Ts is held to: designer.model.rules)
MAX_SAMPLE_TIME = 1.0
#: samples of a run the spec states ([check] duration, [simulation] duration) at its Ts
MAX_RUN_SAMPLES = 1_000_000
#: the most [uncertainty] worlds [check] uncertainty_worlds may ask the measured battery for
MAX_UNCERTAINTY_WORLDS = 64
#: the largest seed of the random draws ([simulation] seed, designer sweep --seed): any
#: non-negative integer below it is exact in every integer type the seed passes through
MAX_SEED = 2**62
#: the most plant solver steps (samples x [simulation] plant_substeps) of a stated run
MAX_PLANT_STEPS = 20_000_000
#: [simulation] plant_solver: how the true plant is integrated between samples, u held
PLANT_SOLVERS = ("rk4", "euler")
#: plant_substeps when the spec does not state it, by plant model: the rig's stiff chambers and
#: valve lag need more than one RK4 step per sample for a converged e1 (docs/simulation.md)
DEFAULT_SUBSTEPS = {"nominal": 1, "pneumatic": 2}
MAX_SUBSTEPS = 1000
#: [differentiator] kind = "high_gain": eps is at most this many samples Ts
MAX_EPS_SAMPLES = 1e4
#: float's finite normal range: a float32 spec's numbers are 0 or within it
FLOAT32_SPAN = (1.1754943508222875e-38, 3.4028234663852886e38)

NAME_RE = re.compile(r"[a-z][a-z0-9_]*\Z")
PARAM_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

#: default initial errors (e1, e2) of the nominal-loop simulation of check (l)
DEFAULT_INITIAL_ERRORS = ((1.0, 0.0), (-0.1, 0.0), (0.0, 0.5), (0.01, -0.01))


@dataclass(frozen=True)
class PlantSpec:
    f: sp.Expr
    g: sp.Expr
    f_text: str
    g_text: str
    params: dict  # name -> float, in spec order
    symbols: dict  # name -> sympy Symbol (x, y and the params)


@dataclass(frozen=True)
class ActuatorSpec:
    u_min: float
    u_max: float
    anti_windup: bool = True


@dataclass(frozen=True)
class LimitsSpec:
    """[limits]: bounds the generated code guarantees (states) and enforces (inputs)."""

    state_max: float = 1e6  # every state is clamped to [-state_max, state_max]
    # |x|, |y|, |xd|, |xd_dot|, |xd_ddot| above it is a fault (1) at run time, as a NaN is
    # (params->input_max, tunable); also the input range static analysis and the checks assume
    input_max: float = 1e3


@dataclass(frozen=True)
class CheckSpec:
    """Settings of the numerical nominal-loop check (l)."""

    initial_errors: tuple = DEFAULT_INITIAL_ERRORS
    duration: float = 30.0
    tolerance: float = 1e-4  # converged: final |e1| envelope below tolerance * |e(0)|
    #: the [uncertainty] worlds the measured battery runs: "corners" (every corner of the ranges),
    #: an integer N (N Latin-hypercube quantile draws), or None: the corners when there are at
    #: most designer.measured.worlds.MAX_CORNERS of them, else that many draws
    uncertainty_worlds: str | int | None = None


@dataclass(frozen=True)
class DifferentiatorSpec:
    """[differentiator]: the velocity estimator -- ``kind = "levant"`` (default), Levant's
    first-order robust exact differentiator (L, lambda1, lambda0), or ``"high_gain"``, Khalil's
    linear high-gain observer (eps, alpha1, alpha2); :mod:`designer.laws.differentiator`."""

    L: float | None = None  # levant: bound of |x''| the differentiator is designed for, m/s^2
    lambda1: float = 1.5
    lambda0: float = 1.1
    kind: str = "levant"
    eps: float | None = None  # high_gain: time scale of the observer's poles, s
    alpha1: float = 2.0
    alpha2: float = 1.0

    @property
    def values(self) -> dict:
        """The parameters of this kind, by key (:data:`designer.laws.differentiator.KEYS`)."""
        return {k: getattr(self, k) for k in differentiator_keys(self.kind)}


@dataclass(frozen=True)
class IoSpec:
    """[io]: the code's boundary on the rig -- sensor volts in, valve volts out, the reference."""

    reference: sp.Expr  # x_d(t) the ISR generates
    reference_text: str
    sensor_volts_min: float = 0.0  # V at the start of the stroke
    sensor_volts_max: float = 10.0  # V at its end
    stroke: float = 0.5  # m
    position_offset: float = 0.25  # m: controller x = sensor position - offset
    adc_bits: int = 16
    adc_volts_min: float = -10.0
    adc_volts_max: float = 10.0
    valve_centre: float = 5.0  # V: the valve's centre (no flow)
    valve_gain: float = 1.0  # V per unit of u
    valve_volts_min: float = 0.0
    valve_volts_max: float = 10.0


@dataclass(frozen=True)
class SimulationSpec:
    """The [simulation] section: the scenario ``designer simulate`` runs (docs/spec.md lists its keys)."""

    duration: float
    x0: float
    y0: float
    reference: sp.Expr  # x_d(t)
    reference_text: str
    disturbance: sp.Expr  # w(t, x, y)
    disturbance_text: str
    plant: PlantSpec  # the true plant (the nominal one unless [simulation.plant] is given)
    estimator_off_at: float | None
    settling_band: float | None
    compare: dict  # law key -> raw gain table (validated when the spec is loaded)
    t: sp.Symbol
    plant_model: str = "nominal"  # "nominal": x' = y, y' = f + g u + w;  "pneumatic": the rig
    pneumatic: dict | None = None  # the rig's parameters (designer.sim.pneumatic.PARAMETERS)
    sensor_noise: float = 0.0  # RMS noise on the measured position (V with [io], else m)
    seed: int = 1
    settle_time: float = 10.0  # s: the part of each phase the experiment metrics leave out
    #: how the true plant is integrated between samples (u held): "rk4" or "euler" (the paper's)
    plant_solver: str = "rk4"
    plant_substeps: int = 1  # solver steps per sample Ts (default: DEFAULT_SUBSTEPS of the plant model)


@dataclass(frozen=True)
class ExportSpec:
    """[export]: what ``generate`` and ``run`` write beside the sources."""

    fmu: tuple = ()  # FMI versions (2, 3): <name>_fmi<N>.fmu of the controller in the output directory


@dataclass(frozen=True)
class Spec:
    """A validated spec: every table of the TOML file, read, checked and typed (immutable).

    ``designer.load`` makes one (:attr:`designer.api.Design.spec`); nothing of it is evaluated as
    code -- the expressions are sympy trees built from the allowed vocabulary.

    Attributes
    ----------
    name : str
        The design's name, the prefix of every generated file and C identifier.
    sample_time : float
        Ts, s.
    precision : {"float64", "float32"}
        The generated code's arithmetic (:attr:`dtype` is its C type).
    plant : PlantSpec
        ``[plant]``: f and g as sympy expressions of x, y and the parameters, their values.
    law : str
        The control law's key (``"ntsm_ude"``, ``"pid"``, ..., ``"custom"``).
    gains : dict
        The law's gains by name, validated by the law (``rho``, ``T``, ``k``, ``p``, ``q``, ...).
    actuator : ActuatorSpec or None
        ``[actuator]``: the limits of u and the anti-windup, or None without limits.
    check : CheckSpec
        ``[check]``: the measured battery's initial errors, duration and tolerance.
    source : str
        The TOML text the spec was read from.
    simulation : SimulationSpec or None
        ``[simulation]``: the scenario and the true plant; None without one.
    limits : LimitsSpec
        ``[limits]``: the magnitudes the step accepts before it faults.
    differentiator : DifferentiatorSpec or None
        ``[differentiator]``: the velocity estimate from the measured position, or None (y measured).
    io : IoSpec or None
        ``[io]``: the board's scaling of x and u (the fixed-rate entry), or None.
    sha256 : str
        The SHA-256 of :attr:`source`, quoted by every generated file.
    origin : str
        Where the text came from (a path, ``<stdin>``, ``<spec>``).
    analysis, requirements, export, uncertainty, tune, fit
        The optional tables of the same names (their defaults when absent).
    units : dict
        ``[units]``: name -> unit label (checked by pint; labels only, never arithmetic).
    """

    name: str
    sample_time: float
    precision: str
    plant: PlantSpec
    law: str
    gains: dict  # law-specific, validated by the law
    actuator: ActuatorSpec | None
    check: CheckSpec
    source: str = field(repr=False)
    simulation: SimulationSpec | None = None
    limits: LimitsSpec = LimitsSpec()
    differentiator: DifferentiatorSpec | None = None
    io: IoSpec | None = None
    sha256: str = ""
    origin: str = ""
    analysis: AnalysisSpec = field(default_factory=AnalysisSpec)  # [analysis], optional
    requirements: RequirementsSpec = field(default_factory=RequirementsSpec)  # [requirements], optional
    export: ExportSpec = ExportSpec()  # [export], optional
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)  # [uncertainty], optional
    units: dict = field(default_factory=dict)  # [units], optional: name -> unit string
    tune: TuneSpec = field(default_factory=TuneSpec)  # [tune], optional: designer tune's objective
    fit: FitSpec = field(default_factory=FitSpec)  # [fit], optional: designer fit's summary targets

    @property
    def dtype(self) -> str:
        """The C type of the generated code's reals: ``"float"`` or ``"double"``."""
        return "float" if self.precision == "float32" else "double"

    @property
    def meta(self) -> dict:
        """What every generated file's do-not-edit preamble quotes: ``version`` (designer's),
        ``name`` and ``spec_sha256`` (:func:`designer.codegen.render.preamble_lines`)."""
        return {"version": __version__, "name": self.name, "spec_sha256": self.sha256}


def load_spec(path) -> Spec:
    """Read and validate the spec at ``path`` (``"-"``: standard input); a regular file of at most
    :data:`MAX_SPEC_BYTES` (:mod:`designer.spec.source`)."""
    data = read_spec_bytes(path, MAX_SPEC_BYTES)
    return parse_spec(data, origin="<stdin>" if str(path) == "-" else str(Path(path)))


def parse_spec(data: bytes, origin: str = "<spec>") -> Spec:
    """Validate spec bytes; see the module docstring."""
    if len(data) > MAX_SPEC_BYTES:
        raise SpecError("spec", f"file is {len(data)} bytes; the limit is {MAX_SPEC_BYTES}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError("spec", f"not UTF-8 text (byte {exc.start})") from None
    doc = parse_toml(text)
    try:
        return _from_document(doc, text, data, origin)
    except SpecError as first:
        more = _further_errors(doc, first, lambda d: _from_document(d, text, data, origin))
        if more:
            raise SpecErrors([first, *more]) from None
        raise


#: at most this many errors of one spec are reported at once
MAX_REPORTED_ERRORS = 20
#: tables whose keys are names the rest of the spec may use: an error there ends the search (a
#: later "unknown name" would be its consequence, not the user's)
_NAMING_TABLES = ("plant.params.", "simulation.plant.params.", "controller.gains.", "controller.states.",
                  "controller.signals.")


def _remove(doc: dict, key: str) -> bool:
    """Delete ``key`` (dotted, list indices ignored) from the parsed document; False when it is
    not there."""
    parts = re.sub(r"\[\d+\]", "", key).split(".")
    node = doc
    for part in parts[:-1]:
        node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            return False
    if not isinstance(node, dict) or parts[-1] not in node:
        return False
    del node[parts[-1]]
    return True


#: keys that choose which other keys a table takes: an error there ends the search too (with the key
#: set aside, the default's complaints about the chosen kind's keys would be its consequence)
_SELECTOR_KEYS = ("differentiator.kind", "simulation.plant_model")


#: stand-ins for required keys, so that reading can go on past a bad value (never used as design);
#: a [controller] gain's is its law's compare default, where the law places it (:func:`_stand_ins`)
_STAND_INS = {"name": "spec", "sample_time": 1e-4, "plant.f": "0", "plant.g": "1", "controller.law": next(iter(LAWS)),
              "simulation.duration": 1.0}
#: optional tables nothing else in the spec depends on: one with a bad required key is set aside
_INDEPENDENT_TABLES = ("actuator", "check", "limits", "analysis", "requirements", "export", "units", "tune", "fit")


def _dotted(table: dict, prefix: str) -> dict:
    out = {}
    for k, v in table.items():
        out.update(_dotted(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def _stand_ins(doc: dict) -> dict:
    """:data:`_STAND_INS` and the document's law's gains: its compare defaults as the law writes its
    ``[controller]`` table (:meth:`designer.laws.Law.to_table`); none for a law without defaults
    (a custom law) or a ``law`` that names none."""
    ctl = doc.get("controller")
    key = ctl.get("law") if isinstance(ctl, dict) else None
    law = LAWS.get(key) if isinstance(key, str) else None
    if law is None or not law.defaults:
        return _STAND_INS
    return {**_STAND_INS, **_dotted(law.to_table(law.default_gains()), "controller.")}


def _set_aside(doc: dict, key: str, seen_twice: bool) -> bool:
    """Make ``key``'s error go away so that the rest can be read: a stand-in value, or the key
    removed, or (``seen_twice``: the key is required) its independent table removed."""
    bare = re.sub(r"\[\d+\]", "", key)
    if seen_twice:
        table = bare.split(".")[0]
        return table in _INDEPENDENT_TABLES and _remove(doc, table)
    stand_ins = _stand_ins(doc)
    if bare in stand_ins and _remove(doc, bare):
        node = doc
        *path, last = bare.split(".")
        for part in path:
            node = node.setdefault(part, {})
        node[last] = stand_ins[bare]
        return True
    return _remove(doc, bare)


def _further_errors(doc: dict, first: SpecError, parse) -> list[SpecError]:
    """The errors after ``first``: the offending key set aside (:func:`_set_aside`) and the spec
    read again, up to :data:`MAX_REPORTED_ERRORS` -- stopping where setting a key aside could
    itself cause the next error (a name others refer to, a table others depend on)."""
    found, seen = [], [first.key, *first.covers]
    work = copy.deepcopy(doc)
    last, twice = first, False
    while len(found) + 1 < MAX_REPORTED_ERRORS:
        if (any(last.key.startswith(t) for t in _NAMING_TABLES) or last.key in _SELECTOR_KEYS
                or not _set_aside(work, last.key, twice)):
            break
        try:
            parse(work)
            break
        except SpecError as exc:
            if exc.key == last.key and not twice:
                twice = True  # a required key removed: set its table aside, if nothing depends on it
                continue
            if any(exc.key == k or exc.key.startswith(k + ".") or k.startswith(exc.key + ".") for k in seen):
                break
            found.append(exc)
            seen.extend((exc.key, *exc.covers))
            last, twice = exc, False
    return found


def _from_document(doc: dict, text: str, data: bytes, origin: str) -> Spec:
    """The spec of a parsed TOML document (``text``/``data``: its source, for the hash)."""
    top = Table(doc, "")
    name = _name(top.string("name"))
    ts = top.number("sample_time", gt=0.0)
    if ts > MAX_SAMPLE_TIME:
        raise SpecError("sample_time", f"must be at most {MAX_SAMPLE_TIME:g} s for a real-time loop, got {ts!r}")
    if ts < MIN_SAMPLE_TIME:
        raise SpecError("sample_time", f"must be at least {MIN_SAMPLE_TIME:g} s, got {ts!r}")
    precision = top.string("precision", "float64", choices=("float64", "float32"))
    if precision == "float32":  # every number the float code is printed with must be a normal float
        top.span = FLOAT32_SPAN
        check_number(ts, "sample_time", span=FLOAT32_SPAN)

    ctl = top.table("controller")
    law_key = ctl.string("law", choices=tuple(LAWS))
    # with a [simulation], --compare all builds every law around the same plant parameters
    laws = tuple(LAWS) if top.has("simulation") else (law_key,)
    law = LAWS[law_key]
    plant = _plant(top.table("plant"), laws)
    gains = parse_custom(ctl, plant) if law_key == "custom" else law.parse(ctl)
    if law_key == "custom":  # a signal is a local of <name>_step: none may hide the C's own names
        for signal_name, _ in law.gain_record(gains).definition.signals:
            check_own_identifier(signal_name, f"controller.signals.{signal_name}", name)
    ctl.finish()

    act = top.table("actuator", required=False)
    actuator = None
    if act is not None:
        lo = act.number("u_min")
        hi = act.number("u_max")
        if not lo < hi:
            raise SpecError("actuator.u_max", f"must be greater than u_min ({lo!r}), got {hi!r}")
        aw = act.raw("anti_windup", True)
        if not isinstance(aw, bool):
            raise SpecError("actuator.anti_windup", f"must be true or false, got {aw!r}")
        act.finish()
        actuator = ActuatorSpec(lo, hi, aw)

    check = _check(top.table("check", required=False), ts)
    lt = top.table("limits", required=False)
    limits = LimitsSpec()
    if lt is not None:
        limits = LimitsSpec(lt.number("state_max", 1e6, gt=0.0), lt.number("input_max", 1e3, gt=0.0))
        lt.finish()
    differentiator = _differentiator(top.table("differentiator", required=False), ts)
    io = _io(top.table("io", required=False))
    simulation = _simulation(top.table("simulation", required=False), plant, law_key, LAWS, io)
    if simulation is not None:
        _within_samples("simulation.duration", simulation.duration, ts)
        _within_plant_steps(simulation, ts)
        _rig_integrable(simulation, ts)
    _within_input_max(doc, limits, check, simulation, ts)
    scenario = (scenario_frequencies(simulation.disturbance, simulation.t, ts) if simulation is not None
                else None)  # fmt: skip
    analysis = parse_analysis(top.table("analysis", required=False), law.estimator_filter(gains), ts, scenario)
    requirements = parse_requirements(top.table("requirements", required=False))
    export = _export(top.table("export", required=False))
    uncertainty = parse_uncertainty(top.table("uncertainty", required=False), _true_plant_params(simulation),
                                    simulation.sensor_noise if simulation is not None else None)  # fmt: skip
    _draws_can_run(uncertainty, simulation, limits)
    numeric_gains = {k for k, v in gains.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    unit_names = set(plant.params) | (numeric_gains - {"order"}) | set(_true_plant_params(simulation))
    units = parse_units(top.table("units", required=False), unit_names)
    tune = parse_tune(top.table("tune", required=False), simulation.duration if simulation is not None else None)
    fit = parse_fit(top.table("fit", required=False), simulation,
                    _true_plant_params(simulation) if simulation is not None else plant.params)  # fmt: skip
    top.finish()
    return Spec(
        name=name,
        sample_time=ts,
        precision=precision,
        plant=plant,
        law=law_key,
        gains=gains,
        actuator=actuator,
        check=check,
        source=text,
        sha256=hashlib.sha256(data).hexdigest(),
        origin=origin,
        simulation=simulation,
        limits=limits,
        analysis=analysis,
        requirements=requirements,
        export=export,
        uncertainty=uncertainty,
        units=units,
        tune=tune,
        fit=fit,
        differentiator=differentiator,
        io=io,
    )


def differentiator_keys(kind: str) -> dict:
    """The keys of ``[differentiator]`` of ``kind`` with their defaults (None: required)."""
    return DIFFERENTIATOR_KEYS[kind]


def _differentiator(dt: Table | None, ts: float) -> DifferentiatorSpec | None:
    """[differentiator]: ``kind`` and that kind's keys, each bounded like a gain; a key of the
    other kind is refused by name, and a high-gain observer whose forward-Euler step at Ts is
    not stable is refused (``eps`` named, with the smallest stable eps)."""
    if dt is None:
        return None
    kind = dt.string("kind", "levant", choices=DIFFERENTIATOR_KINDS)
    keys = differentiator_keys(kind)
    for other, their in DIFFERENTIATOR_KEYS.items():
        for k in their:
            if other != kind and k not in keys and dt.has(k):
                raise SpecError(dt.key(k), f"is a key of kind = {other!r}; kind = {kind!r} takes "
                                           f"{', '.join(keys)}")  # fmt: skip
    values = {}
    for k, default in keys.items():
        v = dt.number(k, gt=0.0) if default is None else dt.number(k, default, gt=0.0)
        if not GAIN_MIN <= v <= GAIN_MAX:
            raise SpecError(dt.key(k), f"must satisfy {GAIN_MIN:g} <= {k} <= {GAIN_MAX:g}, got {v!r}")
        values[k] = v
    dt.finish()
    if kind == "high_gain":
        if values["eps"] > MAX_EPS_SAMPLES * ts:
            raise SpecError(dt.key("eps"), f"must be at most {MAX_EPS_SAMPLES:g} Ts = {MAX_EPS_SAMPLES * ts:g} s (poles "
                                           f"no slower than 1/{MAX_EPS_SAMPLES:g} of the sample rate), got "
                                           f"{values['eps']!r}")  # fmt: skip
        radius, eps_min = high_gain_euler(ts, values["eps"], values["alpha1"], values["alpha2"])
        if not radius < 1.0:
            raise SpecError(dt.key("eps"), f"the observer's forward-Euler step at Ts = {ts:g} s is not stable "
                                           f"(spectral radius {radius:.4g} >= 1): eps must exceed {eps_min:.4g} s "
                                           f"for alpha1 = {values['alpha1']:g}, alpha2 = {values['alpha2']:g}")  # fmt: skip
    return DifferentiatorSpec(kind=kind, **values)


def _name(v: str) -> str:
    if not NAME_RE.match(v):
        raise SpecError("name", f"must be a lower-case C identifier [a-z][a-z0-9_]*, got {v!r}")
    if len(v) > MAX_NAME_LEN:
        raise SpecError("name", f"must be at most {MAX_NAME_LEN} characters, got {len(v)}")
    if v in C_KEYWORDS:
        raise SpecError("name", f"{v!r} is a C/C++ keyword")
    if v in C_HEADERS or v in SYSTEM_HEADERS:
        raise SpecError("name", f"{v!r} would make the generated {v}.h shadow the system header <{v}.h> (a build "
                                "with -I DIR finds it first)")  # fmt: skip
    return v


def _plant(t: Table, laws: tuple, base: PlantSpec | None = None) -> PlantSpec:
    """A plant table: its parameters (names checked against everything ``laws`` build) and f, g.

    With ``base`` (the nominal plant, for [simulation.plant]) the table states only what differs:
    f and g default to the base's, and its parameters start from the base's values."""
    x, y = sp.Symbol("x", real=True), sp.Symbol("y", real=True)
    params = {}
    symbols = {"x": x, "y": y}
    pt = t.table("params", required=False)
    if pt is not None and len(pt.data) > MAX_PLANT_PARAMS:
        raise SpecError(pt.path, f"at most {MAX_PLANT_PARAMS} parameters, got {len(pt.data)}")
    if base is not None:
        overrides = dict(pt.data) if pt is not None else {}
        for pname, value in base.params.items():
            if pname not in overrides:
                params[pname] = value
                assume = {"positive": True} if value > 0 else {"negative": True} if value < 0 else {"real": True}
                symbols[pname] = sp.Symbol(pname, **assume)
    if pt is not None:
        for pname, value in pt.data.items():
            key = pt.key(pname)
            if not PARAM_RE.match(pname):
                raise SpecError(key, "parameter names must be identifiers [A-Za-z][A-Za-z0-9_]*")
            if len(pname) > 31:
                raise SpecError(key, "parameter names must be at most 31 characters")
            check_param_name(pname, key, laws)
            val = check_number(value, key, span=t.span)
            params[pname] = val
            # the sign assumption lets the checks prove g != 0; a tuned value keeps the spec's sign
            assume = {"positive": True} if val > 0 else {"negative": True} if val < 0 else {"real": True}
            symbols[pname] = sp.Symbol(pname, **assume)
            pt.used.add(pname)
    f_text = t.raw("f") if base is None else t.raw("f", base.f_text)
    g_text = t.raw("g") if base is None else t.raw("g", base.g_text)
    f = parse_expression(f_text, t.key("f"), symbols)
    g = parse_expression(g_text, t.key("g"), symbols)
    if g == 0:
        raise SpecError(t.key("g"), "g is identically zero: the plant cannot be controlled")
    _at_values(t, f, g, params, symbols)
    t.finish()
    return PlantSpec(f=f, g=g, f_text=f_text, g_text=g_text, params=params, symbols=symbols)


def _at_values(t: Table, f: sp.Expr, g: sp.Expr, params: dict, symbols: dict) -> None:
    """f and g at the spec's parameter values: defined, g not identically 0 -- else every sample of
    the generated step would fault (u = 0 for good); and, in a float32 spec, every constant a
    normal float.  (Where in the operating range g vanishes is check (g0)'s question.)"""
    exact = {symbols[n]: sp.Rational(v) for n, v in params.items()}  # the doubles' exact values
    for key, expr in ((t.key("f"), f), (t.key("g"), g)):
        if t.span is not None:
            for num in expr.atoms(sp.Float, sp.Rational):
                mag = abs(float(num))
                if mag != 0 and not t.span[0] <= mag <= t.span[1]:
                    raise SpecError(key, f"the constant {num} is outside float's finite normal range "
                                         f"{t.span[0]:.8g} <= |c| <= {t.span[1]:.8g} (precision = \"float32\")")  # fmt: skip
        nominal = expr.xreplace(exact)
        if nominal.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            zeros = ", ".join(f"{n} = {v:g}" for n, v in params.items() if v == 0) or "the spec's values"
            raise SpecError(key, f"is undefined at the spec's parameter values ({zeros}): {nominal}")
        if expr is g and sp.simplify(nominal) == 0:
            vals = ", ".join(f"{n} = {v:g}" for n, v in params.items() if symbols[n] in g.free_symbols)
            raise SpecError(key, f"g vanishes at the spec's parameter values ({vals}): u = (tau + xd'' - f)/g would be "
                                 "undefined at every sample (the controller would fault forever)")  # fmt: skip


def _within_plant_steps(sim: SimulationSpec, ts: float) -> None:
    """The plant's solver steps of the stated run, samples x plant_substeps, are at most
    :data:`MAX_PLANT_STEPS`: the substeps multiply the cost of every run of the loop."""
    n = sim.duration / ts * sim.plant_substeps
    if n > MAX_PLANT_STEPS:
        raise SpecError("simulation.plant_substeps",
                        f"{sim.duration:g} s at sample_time = {ts:g} s with {sim.plant_substeps} plant substeps is "
                        f"{n:.3g} plant steps; a run has at most {MAX_PLANT_STEPS:.0e} (at most "
                        f"{max(1, int(MAX_PLANT_STEPS * ts / sim.duration))} substeps for this run)")  # fmt: skip


def _rig_integrable(sim: SimulationSpec, ts: float) -> None:
    """The rig's fast modes with a closed form (:func:`designer.plants.pneumatic.fast_modes`) lie in
    the plant solver's stability region at its step h = Ts / plant_substeps."""
    if sim.plant_model != "pneumatic":
        return
    bad = integrable(sim.pneumatic, ts / sim.plant_substeps, sim.plant_solver)
    if bad:
        key, zh, what = bad[0]
        need = next((n for n in range(sim.plant_substeps, MAX_SUBSTEPS + 1)
                     if not integrable(sim.pneumatic, ts / n, sim.plant_solver)), None)  # fmt: skip
        hint = f"plant_substeps >= {need}" if need else "a value that keeps the mode slower"
        raise SpecError(f"simulation.pneumatic.{key}",
                        f"the {what} mode has |lambda| h = {zh:.3g} at h = Ts/{sim.plant_substeps} = "
                        f"{ts / sim.plant_substeps:.3g} s, outside {sim.plant_solver}'s stability region: the "
                        f"plant cannot be integrated (use {hint}, or change {key})")  # fmt: skip


def _within_samples(key: str, duration: float, ts: float) -> None:
    """A stated run of ``duration`` s at Ts has at most :data:`MAX_RUN_SAMPLES` samples: the cost of
    every run (memory of its log, time) is bounded."""
    n = duration / ts
    if n > MAX_RUN_SAMPLES:
        raise SpecError(key, f"{duration:g} s at sample_time = {ts:g} s is {n:.3g} samples; a run has at most "
                             f"{MAX_RUN_SAMPLES:.0e} (at most {MAX_RUN_SAMPLES * ts:g} s at this Ts)")  # fmt: skip


def _within_input_max(doc: dict, limits: LimitsSpec, check: CheckSpec, sim: SimulationSpec | None, ts: float) -> None:
    """The spec's own runs start and stay within ``[limits] input_max``: the controller faults (1)
    on every input beyond it and computes no u, so a ``[check]`` initial error, a ``[simulation]``
    initial state or a reference value (x_d, x_d', x_d'' at any sample) beyond it would be a run
    in which the controller never acts.  One error, keyed ``limits.input_max`` when the spec states
    it (the message names the value it excludes), else the value's own key -- so that setting the
    key aside, to read on, does not report the same conflict again."""
    m = limits.input_max
    stated = "input_max" in (doc.get("limits") or {})

    def refuse(where, what, fix):
        key = "limits.input_max" if stated else where
        limit = f"[limits] input_max = {m:g}{'' if stated else ' (its default)'}"
        raise SpecError(key, f"{where}: {what} is beyond {limit}: the controller faults on every such input and "
                             f"computes no u; {fix}")  # fmt: skip

    own_errors = "initial_errors" in (doc.get("check") or {})
    for i, e in enumerate(check.initial_errors):
        if not (abs(e[0]) <= m and abs(e[1]) <= m):
            where = f"check.initial_errors[{i}]" if own_errors else "check.initial_errors (the default)"
            refuse(where, f"the initial error ({e[0]:g}, {e[1]:g})", "raise input_max or start within it")
    if sim is None:
        return
    for name, v in (("x0", sim.x0), ("y0", sim.y0)):
        if not abs(v) <= m:
            refuse(f"simulation.{name}", f"{v:g}", "raise input_max or start within it")
    key = "simulation.reference" if "reference" in (doc.get("simulation") or {}) else "io.reference"
    n = max(1, round(sim.duration / ts))
    for order, label in ((0, "x_d"), (1, "x_d'"), (2, "x_d''")):
        expr = sp.diff(sim.reference, sim.t, order) if order else sim.reference
        peak, t_peak, t_first = _peak_at_samples(expr, sim.t, n, ts, m)
        if not peak <= m:
            first = "" if t_first in (None, t_peak) else f", first beyond it at t = {t_first:g} s"
            refuse(key, f"{label} reaching {peak:g} (at t = {t_peak:g} s{first})", "raise input_max or change the "
                   "reference")  # fmt: skip


def _peak_at_samples(expr, t_sym, n: int, ts: float, m: float):
    """``(peak, t_peak, t_first)``: the largest |expr| over the sample instants k Ts, k < n (a NaN
    counts as infinite), where it is, and the first instant beyond ``m`` (None: none)."""
    if not expr.free_symbols:  # a constant: one value
        return abs(float(expr)), 0.0, 0.0
    fn = sp.lambdify(t_sym, expr, "numpy")
    peak, t_peak, t_first = 0.0, 0.0, None
    for k0 in range(0, n, 250_000):  # the sample instants the controller sees, in bounded chunks
        t = np.arange(k0, min(n, k0 + 250_000), dtype=float) * ts
        with np.errstate(all="ignore"):
            vals = np.abs(np.broadcast_to(np.asarray(fn(t), dtype=float), t.shape))
        bad = ~(vals <= m)  # NaN counts as beyond
        if bad.any() and t_first is None:
            t_first = float(t[int(np.argmax(bad))])
        j = int(np.argmax(np.where(np.isnan(vals), np.inf, vals)))
        if not vals[j] <= peak:
            peak, t_peak = float(vals[j]), float(t[j])
    return peak, t_peak, t_first


def _check(t: Table | None, ts: float) -> CheckSpec:
    # the default duration fits the run limit at any Ts (1 s of samples at Ts = 1e-6)
    default = min(CheckSpec.duration, MAX_RUN_SAMPLES * ts)
    if t is None:
        return CheckSpec(duration=default)
    errs = DEFAULT_INITIAL_ERRORS
    if t.has("initial_errors"):
        arr = t.array("initial_errors")
        if not 1 <= len(arr) <= 16:
            raise SpecError(t.key("initial_errors"), "must hold 1 to 16 pairs [e1, e2]")
        out = []
        for i, pair in enumerate(arr):
            k = f"{t.key('initial_errors')}[{i}]"
            if not isinstance(pair, list) or len(pair) != 2:
                raise SpecError(k, "must be a pair [e1, e2]")
            e = (check_number(pair[0], k), check_number(pair[1], k))
            if e == (0.0, 0.0):
                raise SpecError(k, "the zero error is the equilibrium itself; give a non-zero pair")
            out.append(e)
        errs = tuple(out)
    duration = t.number("duration", default, gt=0.0, le=600.0)
    _within_samples(t.key("duration"), duration, ts)
    tol = t.number("tolerance", 1e-4, gt=0.0, lt=1.0)
    worlds = None
    if t.has("uncertainty_worlds"):
        raw = t.raw("uncertainty_worlds")
        if raw == "corners":
            worlds = "corners"
        elif isinstance(raw, str):
            raise SpecError(t.key("uncertainty_worlds"), f'must be "corners" or a number of quantile draws '
                                                         f'1..{MAX_UNCERTAINTY_WORLDS}, got {raw!r}')  # fmt: skip
        else:
            worlds = t.integer("uncertainty_worlds", ge=1, le=MAX_UNCERTAINTY_WORLDS)
    t.finish()
    return CheckSpec(initial_errors=errs, duration=duration, tolerance=tol, uncertainty_worlds=worlds)


MAX_SIM_DURATION = 3600.0


def _step(args, fail):
    return Step(args[0])


#: the reference's vocabulary beyond the catalogue: ``step(a)``, 0 for a <= 0 and 1 after -- a
#: set-point change; its derivatives are 0 (the controller sees x_d jump, x_d' and x_d'' stay 0)
REFERENCE_FUNCTIONS = vocabulary("simulation.reference and io.reference (a set-point change, step(t - t0))",
                                 {"step": (1, _step)})  # fmt: skip


def _reference(t: Table, default="0"):
    tsym = sp.Symbol("t", real=True)
    ref_text = t.raw("reference", default)
    reference = parse_expression(ref_text, t.key("reference"), {"t": tsym}, functions=REFERENCE_FUNCTIONS)
    for order in (1, 2):
        d = sp.diff(reference, tsym, order)
        if d.has(sp.DiracDelta, sp.Heaviside, sp.Derivative, sp.Subs):
            raise SpecError(t.key("reference"), "x_d(t) must be twice differentiable (no abs or sign of t; "
                                                "step(t - t0) for a set-point change)")  # fmt: skip
    return reference, ref_text


#: the FMI versions an FMU is exported in ([export] fmu, designer export fmu --fmi)
FMI_VERSIONS = (2, 3)


def _export(t: Table | None) -> ExportSpec:
    if t is None:
        return ExportSpec()
    raw = t.raw("fmu", [])
    versions = raw if isinstance(raw, list) else [raw]
    if any(isinstance(v, bool) or not isinstance(v, int) or v not in FMI_VERSIONS for v in versions):
        raise SpecError(t.key("fmu"), f"must be 2, 3 or a list of them (FMI 2.0, 3.0), got {raw!r}")
    if len(set(versions)) != len(versions):
        raise SpecError(t.key("fmu"), f"names an FMI version twice: {raw!r}")
    t.finish()
    return ExportSpec(tuple(versions))


def _io(t: Table | None) -> IoSpec | None:
    if t is None:
        return None
    ref, ref_text = _reference(t, None)
    d = IoSpec(ref, ref_text)
    vals = {}
    for f in ("sensor_volts_min", "sensor_volts_max", "position_offset", "adc_volts_min", "adc_volts_max",
              "valve_centre", "valve_volts_min", "valve_volts_max"):
        vals[f] = t.number(f, getattr(d, f))
    vals["stroke"] = t.number("stroke", d.stroke, gt=0.0)
    vals["valve_gain"] = t.number("valve_gain", d.valve_gain)
    if vals["valve_gain"] == 0:
        raise SpecError(t.key("valve_gain"), "must not be 0 (u would not reach the valve)")
    vals["adc_bits"] = t.integer("adc_bits", d.adc_bits, ge=1, le=32)
    for lo, hi in (("sensor_volts_min", "sensor_volts_max"), ("adc_volts_min", "adc_volts_max"),
                   ("valve_volts_min", "valve_volts_max")):  # fmt: skip
        if not vals[lo] < vals[hi]:
            raise SpecError(t.key(hi), f"must be greater than {lo} ({vals[lo]!r}), got {vals[hi]!r}")
    if not vals["valve_volts_min"] <= vals["valve_centre"] <= vals["valve_volts_max"]:
        raise SpecError(t.key("valve_centre"), "must lie within [valve_volts_min, valve_volts_max]")
    t.finish()
    return IoSpec(ref, ref_text, **vals)


def _draws_can_run(unc: UncertaintySpec, sim: SimulationSpec | None, limits: LimitsSpec) -> None:
    """Every plant ``[uncertainty]`` can draw is one the loop can run: its input gain c g keeps
    its sign over the ranges and the operating range, and a rig parameter stays in the domain
    ``[simulation.pneumatic]`` accepts (:mod:`designer.spec.uncertainty`)."""
    if sim is None or not unc.entries:
        return
    if sim.plant_model == "pneumatic":
        refuse_outside_domain(unc, {k: parameter_bounds(k) for k in sim.pneumatic})
        refuse_vanishing_gain(unc, None, {}, {}, limits.input_max)  # u reaches the valve through c alone
    else:
        refuse_vanishing_gain(unc, sim.plant.g, sim.plant.symbols, sim.plant.params, limits.input_max)


def _true_plant_params(sim: SimulationSpec | None) -> dict:
    """``{name: nominal}`` of the true plant's parameters: the rig model's, or the scenario's plant."""
    if sim is None:
        return {}
    return dict(sim.pneumatic) if sim.plant_model == "pneumatic" else dict(sim.plant.params)


def _simulation(t: Table | None, nominal: PlantSpec, law_key: str, laws, io=None) -> SimulationSpec | None:
    if t is None:
        return None
    tsym = sp.Symbol("t", real=True)
    duration = t.number("duration", gt=0.0, le=MAX_SIM_DURATION)
    x0 = t.number("x0", 0.0)
    y0 = t.number("y0", 0.0)
    reference, ref_text = _reference(t, io.reference_text if io is not None else "0")
    plant_model = t.string("plant_model", "nominal", choices=("nominal", "pneumatic"))
    pneumatic = None
    if plant_model == "pneumatic":
        if io is None:
            raise SpecError(t.key("plant_model"), "the pneumatic rig needs an [io] section (sensor and valve volts)")
        pneumatic = parse_pneumatic(t.table("pneumatic", required=False))
    elif t.has("pneumatic"):
        raise SpecError(t.key("pneumatic"), 'only with plant_model = "pneumatic"')
    noise = t.number("sensor_noise", 0.0, ge=0.0)
    seed = t.integer("seed", 1, ge=0, le=MAX_SEED)
    settle = t.number("settle_time", 10.0, ge=0.0)
    solver = t.string("plant_solver", "rk4")
    if solver not in PLANT_SOLVERS:
        hint = (" (an implicit solver is not generated into the C loop; use rk4 with more plant_substeps)"
                if solver == "radau" else "")
        raise SpecError(t.key("plant_solver"), f"must be one of {', '.join(map(repr, PLANT_SOLVERS))}, got "
                                               f"{solver!r}{hint}")  # fmt: skip
    substeps = t.integer("plant_substeps", DEFAULT_SUBSTEPS[plant_model], ge=1, le=MAX_SUBSTEPS)
    pt = t.table("plant", required=False)
    plant = nominal if pt is None else _plant(pt, (), base=nominal)
    dist_text = t.raw("disturbance", "0")
    names = dict(plant.symbols, t=tsym)
    disturbance = parse_expression(dist_text, t.key("disturbance"), names)
    off = t.raw("estimator_off_at", None)
    if off is not None:
        off = check_number(off, t.key("estimator_off_at"), ge=0.0)
    band = t.raw("settling_band", None)
    if band is not None:
        band = check_number(band, t.key("settling_band"), gt=0.0)
    compare = {}
    ct = t.table("compare", required=False)
    if ct is not None:
        for key in ct.data:
            ct.used.add(key)
            if key not in laws or key == "custom":
                known = ", ".join(k for k in laws if k != "custom")
                raise SpecError(ct.key(key), f"not a law of the comparison (one of {known}; a custom law is the "
                                             "spec's own)")  # fmt: skip
            compare[key] = laws[key].parse_compare(Table(ct.data[key], ct.key(key), ct.span))
        ct.finish()
    t.finish()
    return SimulationSpec(duration, x0, y0, reference, ref_text, disturbance, dist_text, plant, off, band, compare, tsym,
                          plant_model, pneumatic, noise, seed, settle, solver, substeps)  # fmt: skip
