"""What a control law contributes to the model.

A law is a symbolic definition and nothing else: it declares its gains (validated spec keys that
become run-time parameters), an ordered list of named signals in the error coordinates
``e1 = x - xd``, ``e2 = y - xd_dot``, and its states with their continuous-time rates (forward
Euler is applied by the lowering, not by the law).  It must define the signal ``tau`` -- the
paper's virtual control of eq. (3) -- and may define ``sigma`` and ``w_hat``.  The model adds
the error definitions, the nominal compensation (2) and the actuator saturation around it, so
every law goes through the same pipeline.

Each gain is declared once, as a :class:`Gain`; parsing the spec, the run-time parameters
(``<name>_params_t``), the description and the law's symbols all read that declaration.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, make_dataclass
from functools import cache, lru_cache

import sympy as sp

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = [
    "GAIN_MAX",
    "GAIN_MIN",
    "EstimatorFilter",
    "Gain",
    "Law",
    "LawContext",
    "LawParts",
    "LawRecord",
    "Param",
    "Signal",
    "State",
    "signal",
]  # fmt: skip

#: every gain's magnitude lies within [GAIN_MIN, GAIN_MAX] (besides its own bounds): far beyond any
#: design a fixed-step loop can run, and products of a few gains stay finite in double precision
GAIN_MIN = 1e-12
GAIN_MAX = 1e12


@dataclass(frozen=True)
class Gain:
    """A gain of a law: the spec key ``controller.<name>`` and a run-time parameter.

    The value must lie in the open interval (``lo``, ``hi``) (``None``: unbounded on that side);
    ``why`` says which theory asks for the bounds, for the error message.  ``unit`` is the gain's
    unit in the terms of ``[units]``: ``[x]``, ``[u]`` and ``s`` (``"1"``: none), or ``""`` where
    none follows -- a gain on a fractional power of e2 mixes a position with a velocity.
    """

    name: str
    doc: str
    lo: float | None = 0.0
    hi: float | None = None
    why: str = ""
    unit: str = ""

    def parse(self, table: Table) -> float:
        """The gain's value from the ``[controller]`` table, validated against its bounds and
        :data:`GAIN_MIN` <= |value| <= :data:`GAIN_MAX`."""
        lo, hi = self.lo, self.hi
        v = table.number(self.name, gt=lo) if hi is None else self._within(table)
        if not GAIN_MIN <= abs(v) <= GAIN_MAX:
            raise SpecError(table.key(self.name), f"must satisfy {GAIN_MIN:g} <= |{self.name}| <= {GAIN_MAX:g} (the "
                                                  f"range of a gain), got {v!r}")  # fmt: skip
        return v

    def _within(self, table: Table) -> float:
        lo, hi = self.lo, self.hi
        v = table.number(self.name)
        if (lo is not None and not v > lo) or (hi is not None and not v < hi):
            if lo is not None and hi is not None:
                rng = f"{lo:g} < {self.name} < {hi:g}"
            elif lo is not None:
                rng = f"{self.name} > {lo:g}"
            else:
                rng = f"{self.name} < {hi:g}"
            raise SpecError(table.key(self.name), f"must satisfy {rng}{' (' + self.why + ')' if self.why else ''}, "
                                                  f"got {v!r}")  # fmt: skip
        return v

    def symbol(self) -> sp.Symbol:
        # a gain keeps the sign its bounds give it: the proofs may rely on it
        """The gain's sympy symbol, with the sign its bounds give it."""
        return sp.Symbol(self.name, positive=True) if self.lo is not None and self.lo >= 0 else sp.Symbol(self.name, real=True)


@dataclass(frozen=True)
class Param:
    """A run-time tunable parameter (a field of ``<name>_params_t``)."""

    name: str
    symbol: sp.Symbol
    value: float
    doc: str


@dataclass(frozen=True)
class Signal:
    """A named intermediate: ``symbol = expr``; ``expr`` may use earlier signals."""

    name: str
    symbol: sp.Symbol
    expr: sp.Expr
    doc: str


@dataclass(frozen=True)
class State:
    """A state that persists between samples.

    Exactly one of ``rate`` (continuous time; advanced by forward Euler at Ts) and ``next``
    (already discrete) is given.
    """

    name: str
    symbol: sp.Symbol
    init: sp.Expr
    doc: str
    rate: sp.Expr | None = None
    next: sp.Expr | None = None


@dataclass(frozen=True)
class LawRecord:
    """The law-specific objects a law's own checks and analysis read (the NTSM+UDE law's surface
    exponents and filter, a custom law's definition): each law that has any subclasses this with
    typed fields, so a reader names an attribute, never a string key."""


@dataclass
class LawParts:
    """What :meth:`Law.build` contributes to the model: parameters, signals and states, the
    extra outputs, structural constants (``#define``) and the law's own :class:`LawRecord`."""

    title: str
    params: list[Param]
    signals: list[Signal]
    states: list[State]
    outputs: list[str]  # extra signal names to expose in the output struct
    constants: dict = field(default_factory=dict)  # structural integers (e.g. p, q) -> #define
    record: LawRecord | None = None  # law-specific objects its checks and analysis read


@dataclass(frozen=True)
class EstimatorFilter:
    """The low-pass filter through which a law estimates the disturbance, at the spec's numbers:
    ``1/(T s + 1)`` (``order = 1``) or ``1/(T^2 s^2 + 2 k T s + 1)`` (``order = 2``), with the
    names of the run-time parameters that set ``T`` and ``k``.

    The measured code asks it for the filter's slowest time constant and for the run-time
    parameters of another (T, k) -- it never spells a gain's name itself."""

    order: int
    T: float
    k: float | None
    T_name: str
    k_name: str | None = None

    @property
    def time_constant(self) -> float:
        """The slowest time constant of the filter, s: ``T`` for order 1; for order 2 the larger
        of the two real ones, ``T/(k - sqrt(k^2 - 1))`` (k >= 1), or ``T/k`` (the envelope, k < 1)."""
        if self.order == 1:
            return self.T
        k = self.k
        # T/(k - sqrt(k^2 - 1)) written without the cancellation (it is 0 in floats for a large k)
        return self.T * (k + math.sqrt(k * k - 1.0)) if k >= 1.0 else self.T / k

    def params(self, T: float | None = None, k: float | None = None) -> dict:
        """``{run-time parameter: value}`` that sets the filter's ``T`` and (order 2) ``k``; a
        value not given is left out (the design's own is kept)."""
        out = {} if T is None else {self.T_name: float(T)}
        if k is not None and self.k_name is not None:
            out[self.k_name] = float(k)
        return out


@dataclass(frozen=True)
class LawContext:
    """What a law may refer to besides its own gains: the errors, the measurements, the nominal
    plant and the applied (saturated) command ``u``."""

    e1: sp.Symbol
    e2: sp.Symbol
    x: sp.Symbol
    y: sp.Symbol
    xd_ddot: sp.Symbol
    ude_enable: sp.Symbol
    f: sp.Expr
    g: sp.Expr
    u: sp.Symbol  # the applied (saturated) command
    u_raw: sp.Symbol  # the command before saturation
    saturates: bool  # an [actuator] is given
    anti_windup: bool  # and its anti-windup is on

    @property
    def nominal_acceleration(self):
        """f + g u with the applied u: what the nominal model says the plant's y' is, minus w."""
        return self.f + self.g * self.u

    @property
    def tau_applied(self):
        """The virtual control the plant actually received (equals tau while u is not saturated)."""
        return self.nominal_acceleration - self.xd_ddot

    @property
    def windup(self):
        """u_raw - u: how far the command is beyond the actuator limits (0 when not saturated)."""
        return self.u_raw - self.u

    @classmethod
    def generic(cls, saturates=True, anti_windup=True) -> "LawContext":
        """A context over plain symbols (general f, g): for deriving what a law builds."""
        r = lambda n: sp.Symbol(n, real=True)  # noqa: E731
        x, y = r("x"), r("y")
        return cls(r("e1"), r("e2"), x, y, r("xd_ddot"), r("ude_enable"), sp.Function("f")(x, y),
                   sp.Function("g")(x, y), r("u"), r("u_raw"), saturates, anti_windup)  # fmt: skip


def signal(name: str, expr, doc: str) -> Signal:
    """A :class:`Signal` named ``name``: a real symbol standing for ``expr``."""
    return Signal(name, sp.Symbol(name, real=True), sp.sympify(expr), doc)


class Law:
    """A control law; see :mod:`designer.laws.ntsm_ude` for the reference one.

    Subclasses set :attr:`key`, :attr:`title`, :attr:`gains` and :attr:`defaults` and implement
    :meth:`build`; a law with gains that are not plain numbers overrides :meth:`parse` and
    :meth:`params`.
    """

    key: str = ""
    title: str = ""
    gains: tuple[Gain, ...] = ()
    #: gains used by ``designer simulate --compare all`` when [simulation.compare.<key>] omits them
    defaults: dict = {}

    @property
    def gain_names(self) -> tuple[str, ...]:
        """Every spec key of the law under [controller] (besides ``law``)."""
        return tuple(g.name for g in self.gains)

    @property
    def gain_units(self) -> dict[str, str]:
        """Each gain whose unit follows from ``[units]`` -> that unit in ``[x]``, ``[u]``, ``s``
        (:attr:`Gain.unit`; :func:`designer.spec.units.gain_unit` writes it in the spec's units)."""
        return {g.name: g.unit for g in self.gains if g.unit}

    def parse(self, table: Table) -> dict:
        """The gains from ``[controller]`` (``table``), validated; unknown keys are the caller's."""
        return {g.name: g.parse(table) for g in self.gains}

    def key_path(self, name: str) -> tuple[str, ...]:
        """Where the gain ``name`` sits in the spec: ``("controller", name)`` unless the law nests it.

        Raises
        ------
        KeyError
            ``name`` is not one of :attr:`gain_names`.
        """
        if name not in self.gain_names:
            raise KeyError(name)
        return ("controller", name)

    #: the tables of the spec the law's gains sit in (key paths; :meth:`key_path` places each gain)
    gain_tables: tuple[tuple[str, ...], ...] = (("controller",),)

    def to_table(self, values: dict) -> dict:
        """The ``[controller]`` table (without ``law``) whose :meth:`parse` gives ``values`` back."""
        return {g.name: values[g.name] for g in self.gains if values.get(g.name) is not None}

    def gain_record(self, values: dict):
        """``values`` (what :meth:`parse` returned) as a frozen record with one attribute per key:
        code outside the law reads ``record.rho``, never ``values["rho"]``."""
        return _record_type(type(self).__name__, tuple(values))(**values)

    def estimator_filter(self, values: dict) -> EstimatorFilter | None:
        """The filter through which the law estimates the disturbance, at ``values``; None for a
        law without one."""
        return None

    def parse_compare(self, table: Table) -> dict:
        """Gains for the comparison: the table's keys over :attr:`defaults`, validated by parse."""
        merged = Table(copy.deepcopy({**self.defaults, **table.data}), table.path, table.span)
        gains = self.parse(merged)
        merged.finish()
        table.used |= set(table.data)
        return gains

    def default_gains(self) -> dict:
        """:attr:`defaults`, parsed."""
        return self.parse_compare(Table({}, f"simulation.compare.{self.key}"))

    def symbols(self, values: dict) -> dict:
        """``{gain name: sympy Symbol}`` of the run-time gains."""
        return {g.name: g.symbol() for g in self.gains}

    def params(self, values: dict) -> list[Param]:
        """The run-time parameters of the gains, in declaration order."""
        sym = self.symbols(values)
        return [Param(g.name, sym[g.name], values[g.name], g.doc) for g in self.gains if g.name in sym]

    def describe(self, values: dict) -> str:
        """``"FOSM, rho = 2, beta = 1"``: the law with its gains."""
        return ", ".join([self.title] + [f"{g.name} = {values[g.name]:g}" for g in self.gains])

    def build(self, ctx: LawContext, values: dict) -> LawParts:  # pragma: no cover - interface
        """The law's parameters, signals and states in the context ``ctx`` at the gains ``values``."""
        raise NotImplementedError

    def configurations(self) -> list[dict]:
        """Gain sets that together build every signal and state the law can have (default: its
        compare defaults)."""
        return [self.default_gains()]

    def internal_names(self) -> frozenset:
        """Every name the law itself uses: gains, signals and states of every configuration."""
        return _internal_names(self)

    def constant_names(self) -> frozenset:
        """The names of the structural ``#define`` s the law's parts ask for (``P``, ``Q``: the
        header's ``<NAME>_P``), over every configuration."""
        return frozenset(n for parts in _configuration_parts(self) for n in parts.constants)


@cache
def _record_type(law_class: str, names: tuple):
    """The frozen record class of a law's gains ``names`` (one per law and set of names)."""
    return make_dataclass(f"{law_class}Gains", list(names), frozen=True)


@lru_cache(maxsize=None)
def _configuration_parts(law: Law) -> tuple:
    """The law built in every configuration, with and without saturation (built once)."""
    return tuple(law.build(LawContext.generic(sat, aw), values) for values in law.configurations()
                 for sat, aw in ((True, True), (False, False)))  # fmt: skip


@lru_cache(maxsize=None)
def _internal_names(law: Law) -> frozenset:
    out = set(law.gain_names)
    for parts in _configuration_parts(law):
        out |= {p.name for p in parts.params} | {s.name for s in parts.signals} | {s.name for s in parts.states}
    return frozenset(out)

