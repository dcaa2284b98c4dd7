"""The simulated world of a spec's [simulation] section, as symbolic systems.

Two systems are lowered through the same IR and printers as the controller:

* the reference: x_d(t) and its first two derivatives, differentiated symbolically;
* the true plant: x' = y, y' = f(x, y) + g(x, y) u + w(t, x, y) with the *true* f, g and
  parameters ([simulation.plant], which may differ from the nominal ones the controller
  compensates), advanced by forward Euler at Ts -- the rig's solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..laws.base import Param, Signal, State
from ..lower import lower_system


@dataclass
class Scenario:
    spec: object
    reference_ir: object
    plant_ir: object
    t: sp.Symbol
    x: sp.Symbol
    y: sp.Symbol
    u: sp.Symbol
    xd: tuple  # (x_d, x_d', x_d'') as expressions of t
    acceleration: sp.Expr  # f + g u + w of the true plant
    disturbance: sp.Expr
    params: list  # Param records of the true plant (Ts, x0, y0, plant params)


def build_scenario(spec) -> Scenario:
    sim = spec.simulation
    if sim is None:
        raise ValueError("the spec has no [simulation] section")
    t = sim.t
    x, y = sim.plant.symbols["x"], sim.plant.symbols["y"]
    u = sp.Symbol("u", real=True)
    ts = sp.Symbol("Ts", positive=True)
    r0 = sim.reference
    xd = (r0, sp.diff(r0, t), sp.diff(r0, t, 2))
    ref_signals = [
        Signal("xd", sp.Symbol("xd", real=True), xd[0], "reference x_d(t)"),
        Signal("xd_dot", sp.Symbol("xd_dot", real=True), xd[1], "dx_d/dt"),
        Signal("xd_ddot", sp.Symbol("xd_ddot", real=True), xd[2], "d2x_d/dt2"),
    ]
    reference_ir = lower_system(
        name=f"{spec.name}_ref", dtype="double", inputs=[("t", t, "real", "time, s")], params=[], states=[],
        signals=ref_signals, outputs=[(s.name, s.symbol, s.doc) for s in ref_signals], constants=[], ts=ts,
    )  # fmt: skip
    params = [Param("Ts", ts, spec.sample_time, "Euler step of the plant, s"),
              Param("x0", sp.Symbol("x0", real=True), sim.x0, "initial position"),
              Param("y0", sp.Symbol("y0", real=True), sim.y0, "initial velocity")]  # fmt: skip
    params += [Param(n, sim.plant.symbols[n], v, "true plant parameter") for n, v in sim.plant.params.items()]
    w = Signal("w", sp.Symbol("w", real=True), sim.disturbance, "disturbance w(t, x, y)")
    acc = sim.plant.f + sim.plant.g * u + w.symbol
    states = [
        State("x", x, params[1].symbol, "position", rate=y),
        State("y", y, params[2].symbol, "velocity", rate=acc),
    ]
    plant_ir = lower_system(
        name=f"{spec.name}_plant", dtype="double",
        inputs=[("t", t, "real", "time, s"), ("u", u, "real", "actuator command")],
        params=params, states=states, signals=[w], outputs=[("w", w.symbol, w.doc)], constants=[], ts=ts,
    )  # fmt: skip
    return Scenario(spec, reference_ir, plant_ir, t, x, y, u, xd, sim.plant.f + sim.plant.g * u + sim.disturbance,
                    sim.disturbance, params)  # fmt: skip
