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
from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = ["Gain", "Param", "Signal", "State", "LawParts", "LawContext", "Law", "signal", "GAIN_MIN", "GAIN_MAX"]

#: every gain's magnitude lies within [GAIN_MIN, GAIN_MAX] (besides its own bounds): far beyond any
#: design a fixed-step loop can run, and products of a few gains stay finite in double precision
GAIN_MIN = 1e-12
GAIN_MAX = 1e12


@dataclass(frozen=True)
class Gain:
    """A gain of a law: the spec key ``controller.<name>`` and a run-time parameter.

    The value must lie in the open interval (``lo``, ``hi``) (``None``: unbounded on that side);
    ``why`` says which theory asks for the bounds, for the error message.
    """

    name: str
    doc: str
    lo: float | None = 0.0
    hi: float | None = None
    why: str = ""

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


@dataclass
class LawParts:
    title: str
    params: list[Param]
    signals: list[Signal]
    states: list[State]
    outputs: list[str]  # extra signal names to expose in the output struct
    constants: dict = field(default_factory=dict)  # structural integers (e.g. p, q) -> #define
    info: dict = field(default_factory=dict)  # law-specific objects the checks read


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

    def to_table(self, values: dict) -> dict:
        """The ``[controller]`` table (without ``law``) whose :meth:`parse` gives ``values`` back."""
        return {g.name: values[g.name] for g in self.gains if values.get(g.name) is not None}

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


@lru_cache(maxsize=None)
def _internal_names(law: Law) -> frozenset:
    out = set(law.gain_names)
    for values in law.configurations():
        for sat, aw in ((True, True), (False, False)):
            parts = law.build(LawContext.generic(sat, aw), values)
            out |= {p.name for p in parts.params} | {s.name for s in parts.signals} | {s.name for s in parts.states}
    return frozenset(out)

