"""The lowered step: one discrete-time step as a flat, ordered list of assignments.

The step follows CONTRACT section 3's timing: at sample k every output is a function of the
state at k and the inputs at k; then each state advances to its value at k+1.  Its rows are
the fields of the generated structs -- inputs, parameters, states, outputs -- and the
assignments over four kinds of names: inputs, params, states and locals (named signals in the
paper's symbols, ``cse<i>`` temporaries, next states).  :mod:`designer.lowering` writes these
records; the printers (:mod:`designer.codegen`) and the numeric evaluations read them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

__all__ = ["StepIR", "Assign", "InputField", "ParamField", "StateField", "OutputField", "Constant", "Update",
           "Derived", "Guard"]  # fmt: skip


@dataclass(frozen=True)
class InputField:
    """A field of ``<name>_in_t``."""

    name: str
    ctype: str  # "real" | "int"
    doc: str


@dataclass(frozen=True)
class ParamField:
    """A run-time parameter with its default: a field of ``<name>_params_t`` (or of the world's)."""

    name: str
    value: float
    doc: str


@dataclass(frozen=True)
class StateField:
    """A field of ``<name>_state_t`` and its initial value (an expression over the parameters)."""

    name: str
    init: sp.Expr
    doc: str


@dataclass(frozen=True)
class OutputField:
    """A field of ``<name>_out_t``: the local symbol whose value it takes."""

    name: str
    symbol: sp.Symbol
    doc: str


@dataclass(frozen=True)
class Constant:
    """A structural ``#define`` (a filter order, ``INPUT_MAX``)."""

    name: str
    value: int | float


@dataclass(frozen=True)
class Update:
    """A state's value at k+1: the local symbol the step stores into it."""

    state: str
    symbol: sp.Symbol


@dataclass(frozen=True)
class Derived:
    """A value over the parameters alone, computed once by ``<name>_init``/``<name>_retune`` and
    read by the step (kept beside the state)."""

    name: str
    symbol: sp.Symbol
    expr: sp.Expr


@dataclass(frozen=True)
class Guard:
    """The fault guard: a non-zero ``fault`` selects the ``hold`` outputs and keeps the state."""

    fault: sp.Symbol
    hold: dict  # output field -> its value on a fault


@dataclass(frozen=True)
class Assign:
    """One assignment of the step's body."""

    name: str
    symbol: sp.Symbol
    expr: sp.Expr
    kind: str  # "signal" | "temp" | "next"
    doc: str = ""


@dataclass
class StepIR:
    """One system (the controller, or a piece of the simulated world) as one discrete step."""

    name: str
    dtype: str  # "double" | "float"
    inputs: list[InputField]
    params: list[ParamField]
    states: list[StateField]
    constants: list[Constant]
    body: list[Assign]
    outputs: list[OutputField]
    updates: list[Update]
    kinds: dict = field(default_factory=dict)  # sympy Symbol -> "input" | "param" | "state" | "local" | "derived"
    output_types: dict = field(default_factory=dict)  # output field -> "real" | "int" (default real)
    #: None for systems without a fault guard
    guard: Guard | None = None
    derived: list[Derived] = field(default_factory=list)

    def used(self, kind):
        """Names of a kind that the body actually reads (only those are copied to locals)."""
        free = set()
        for a in self.body:
            free |= a.expr.free_symbols
        return [s.name for s, k in self.kinds.items() if k == kind and s in free]
