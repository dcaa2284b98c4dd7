"""What a control law contributes to the model.

A law is a symbolic definition and nothing else: it declares its gains (validated spec keys that
become run-time parameters), an ordered list of named signals in the error coordinates
``e1 = x - xd``, ``e2 = y - xd_dot``, and its states with their continuous-time rates (forward
Euler is applied by the lowering, not by the law).  It must define the signal ``tau`` -- the
paper's virtual control of eq. (3) -- and may define ``sigma`` and ``w_hat``.  The model adds
the error definitions, the nominal compensation (2) and the actuator saturation around it, so
every law goes through the same pipeline.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import sympy as sp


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

    spec: object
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


def signal(name: str, expr, doc: str) -> Signal:
    return Signal(name, sp.Symbol(name, real=True), sp.sympify(expr), doc)


class Law:
    """Interface of a law module; see :mod:`designer.laws.ntsm_ude` for the reference one."""

    key: str = ""
    title: str = ""
    gain_names: tuple = ()
    #: gains used by ``designer simulate --compare all`` when [simulation.compare.<key>] omits them
    defaults: dict = {}

    def parse_compare(self, table) -> dict:
        """Gains for the comparison: the table's keys over :attr:`defaults`, validated by parse."""
        from ..tables import Table

        merged = Table(copy.deepcopy({**self.defaults, **table.data}), table.path)
        gains = self.parse(merged)
        merged.finish()
        table.used |= set(table.data)
        return gains

    def parse(self, table) -> dict:  # pragma: no cover - interface
        raise NotImplementedError

    def build(self, ctx: LawContext) -> LawParts:  # pragma: no cover
        raise NotImplementedError

    def checks(self, model, verdict=None) -> list:
        """The law's own checks; ``verdict`` is the measured battery's (a), or None."""
        return []

    def describe(self, spec) -> str:
        return self.title
