"""The lowered world: the [simulation] section's systems and the [io] maps, each one step.

Records only; :func:`designer.lowering.build_scenario` and :func:`designer.lowering.build_io`
write them from a spec.  The printers read the lowered steps and the scalars; the symbolic
pieces (the plant's states and signals, the position, the maps' expressions) are for the
simulation's RK4 reference, which integrates the same plant in casadi.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .step import ParamField, StepIR

__all__ = ["Scenario", "IoSystems", "ExampleRun"]


@dataclass
class IoSystems:
    """The code's boundary on the rig ([io]): sensor volts -> metres, u -> valve volts, x_d(t)."""

    position_ir: StepIR  # volts -> x
    valve_ir: StepIR  # u -> valve volts
    reference_ir: StepIR  # t -> (xd, xd_dot, xd_ddot)
    params: list  # the designer.laws.base.Param records of the maps (io_<name>)
    position_expr: sp.Expr  # x over the symbol volts and the io params
    valve_expr: sp.Expr  # valve volts over the symbol u and the io params
    sample_time: float  # Ts of the fixed-rate entry
    valve_volts_min: float
    valve_volts_max: float
    differentiator: bool  # the controller estimates the velocity itself


@dataclass
class Scenario:
    """The simulated world of one spec: reference, plant, observation, lumped w, sensor."""

    reference_ir: StepIR
    observe_ir: StepIR
    plant_ir: StepIR
    lumped_ir: StepIR
    sensor_ir: StepIR | None
    sensor_expr: sp.Expr | None  # sensor volts over the symbol xm (true x) and the io params
    io: IoSystems | None
    t: sp.Symbol
    u: sp.Symbol  # the plant's input (u, or the valve volts with [io])
    states: list  # the designer.laws.base.State records of the plant (continuous rates)
    signals: list  # the plant's signals (for the RK4 reference)
    position: sp.Expr  # observe: x in the controller's frame, over the plant state
    velocity: sp.Expr
    xd: tuple  # (x_d, x_d', x_d'') as expressions of t
    params: list  # the designer.laws.base.Param records of the true plant
    max_delay: int  # the longest extra delay on u the loop's buffer holds, samples
    valve: bool = False  # the plant's input is the valve volts of [io] (the pneumatic rig)
    world_params: list[ParamField] = field(default_factory=list)  # the loop's run-time world
    seed: int = 1  # of the sensor noise
    plant_rates_ir: StepIR | None = None  # the plant's rates, one output per state (named as the state)


@dataclass(frozen=True)
class ExampleRun:
    """The run a design's example program (``<name>_example.c``) makes: the nominal world it
    integrates (forward Euler at Ts, the [simulation] x0/y0 or the first [check] start), for how
    long, and what it is in words for the program's comment (sympy's spelling: never ``*/``)."""

    world: Scenario
    duration: float
    plant: str  # "f = ..., g = ..." with the parameters' values
    reference: str
    disturbance: str
