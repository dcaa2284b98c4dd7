"""The model's answer to a log: the ``[simulation]`` plant (``[plant]`` without one) replayed in C.

Open loop when the log has the command ``u``: the plant alone, ``u[k]`` held over [t_k, t_k+1),
through the engine's ``<name>_plant_run`` entry (:meth:`designer.engine.CompiledLoop.run_plant`),
after the loop's own actuation (the ``input_gain`` knob and, on the rig, the [io] valve map of
:mod:`designer.lowering.io`, evaluated from its one symbolic definition).  Closed loop
otherwise: the generated controller and the plant (:meth:`~designer.engine.CompiledLoop.run`) on
the spec's ``[simulation]`` reference, which must be the logged one, with the logged estimator
switch.  Either way a run is the compiled C loop with every plant parameter a run-time world
parameter: no rebuild per evaluation, and threads may run it at once (ctypes releases the GIL).
Sensor noise is off in the replay (the noise is in the log); the ADC of [io] stays in a closed
loop, where it is part of the feedback.

The replay starts from the log's first position with y0 = 0 (``x0``, ``y0`` are world parameters
of the loop, which ``--fit-initial`` fits too).  On the rig, the initial chamber pressures follow
the parameters they are made of (:func:`designer.plants.pneumatic.initial_pressures`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..engine import Loop
from ..errors import SpecError
from ..numeric.casadi_bridge import to_casadi
from ..plants.pneumatic import initial_pressures, integrable, parameter_bounds
from ..spec import Spec, parse_spec
from ..spec.edit import edited_text
from .log import Log

__all__ = ["CLOSED_LOOP_DIFF_STEP", "INITIAL_STATE", "REFERENCE_TOLERANCE", "Candidate", "Replay", "candidates",
           "inadmissible"]

#: the largest deviation of the logged reference from the spec's, relative to the reference's
#: largest magnitude (at least 1): the closed-loop replay runs the spec's reference
REFERENCE_TOLERANCE = 1e-6
#: the initial-state parameters ``--fit-initial`` adds (world parameters of the loop)
INITIAL_STATE = ("x0", "y0")
#: the Jacobian's relative step in a closed-loop replay: the sliding-mode loop (and the ADC in its
#: feedback) makes the positions a rough function of the parameters at small scales -- measured
#: on examples/calibration/small_axis.toml, steps of 1e-6 and 1e-4 stall the solver far from the
#: optimum, 1e-3 reaches the noise floor (docs/fit.md)
CLOSED_LOOP_DIFF_STEP = 1e-3
#: the rig parameters the initial chamber pressures are made of
_PRESSURE_INPUTS = ("bore", "rod", "p_supply", "p_atm")


@dataclass(frozen=True)
class Candidate:
    """A parameter the fit may adjust: its spec value, the key path the calibrated spec writes it
    to (None: not a spec key, e.g. the initial state) and its domain (``gt``/``ge``/``lt``/``le``
    bounds as :func:`designer.util.toml_table.check_number` takes them)."""

    name: str
    value: float
    path: tuple | None
    domain: dict


def candidates(spec: Spec) -> dict:
    """``{name: Candidate}``: the true plant's parameters -- the rig model's
    (``[simulation.pneumatic]``), ``[simulation.plant.params]``, or ``[plant.params]`` where the
    scenario has no plant of its own (or there is no ``[simulation]``)."""
    sim = spec.simulation
    if sim is not None and sim.plant_model == "pneumatic":
        return {n: Candidate(n, float(v), ("simulation", "pneumatic", n), parameter_bounds(n))
                for n, v in sim.pneumatic.items()}  # fmt: skip
    own = sim is not None and sim.plant is not spec.plant
    plant = sim.plant if own else spec.plant
    where = ("simulation", "plant", "params") if own else ("plant", "params")
    out = {}
    for n, v in plant.params.items():
        domain = {"gt": 0.0} if v > 0 else {"lt": 0.0} if v < 0 else {}
        out[n] = Candidate(n, float(v), (*where, n), domain)
    return out


def inadmissible(spec: Spec, values: dict, step: float) -> str | None:
    """Why the plant at ``values`` is not one the spec reader accepts at the solver step ``step``
    (None: it is): on the rig, a fast mode the explicit solver cannot integrate
    (:func:`designer.plants.pneumatic.integrable`) -- a run there is numerical noise, not the
    model, so the fit is kept out of it."""
    sim = spec.simulation
    if sim is None or sim.plant_model != "pneumatic":
        return None
    rig = dict(sim.pneumatic)
    rig.update({k: float(v) for k, v in values.items() if k in rig})
    bad = integrable(rig, step / max(1, int(sim.plant_substeps)), sim.plant_solver)
    return None if not bad else f"{bad[0][2]} ({bad[0][0]}: |lambda h| = {bad[0][1]:.3g})"


def _working_spec(spec: Spec, log: Log) -> Spec:
    """``spec`` with a ``[simulation]`` the loop can be built from: the spec's own, or a short one
    when it has none (the open-loop replay uses its plant only; its duration is not the log's)."""
    if spec.simulation is not None:
        return spec
    if not log.open_loop:
        raise SpecError("simulation", "a closed-loop replay (a log without u) runs the [simulation] scenario's "
                                      "reference; the spec has none -- log u, or add [simulation]")  # fmt: skip
    duration = min(1.0, 1000.0 * spec.sample_time)
    text = edited_text(spec.source, {"simulation.duration": duration}, header="designer fit: the replay's spec")
    return parse_spec(text.encode("utf-8"), origin=spec.origin)


class Replay:
    """The log's replay through the model (module docstring): :meth:`positions` of a set of
    parameter values, one per logged sample.

    Parameters
    ----------
    spec : designer.spec.Spec
    log : designer.fit.log.Log
    loop : designer.engine.Loop, optional
        The compiled loop of ``spec`` (built here when not given).
    """

    def __init__(self, spec: Spec, log: Log, loop: Loop | None = None):
        self.spec, self.log = spec, log
        self.work = _working_spec(spec, log)
        self.rig = self.work.simulation.plant_model == "pneumatic"
        self.candidates = candidates(spec)
        self.loop = loop if loop is not None else Loop(self.work)
        self.mode = "open loop" if log.open_loop else "closed loop"
        #: the Jacobian's difference step for this replay (None: the solver's default)
        self.diff_step = None if log.open_loop else CLOSED_LOOP_DIFF_STEP
        base = dict(self.loop.world_defaults)
        base.update(noise=0.0, x0=float(log.x[0]), y0=0.0)
        if log.open_loop:
            base["Ts"] = log.step  # the plant entry integrates over the log's own step
            self._check_step()
            self.u_plant = self._actuation(log.u, base)
            self.ude_off_at = math.inf
        else:
            self._check_closed_loop()
            self.ude_off_at = log.ude_off_at() - float(log.t[0])
        self.base = base

    # ---- checks of the log against the model
    def _check_step(self) -> None:
        if not self.rig:
            return
        substeps = max(1, int(self.loop.world_defaults["plant_substeps"]))
        solver = "rk4" if self.loop.world_defaults["plant_rk4"] else "euler"
        bad = integrable(self.work.simulation.pneumatic, self.log.step / substeps, solver)
        if bad:
            key, z, what = bad[0]
            raise SpecError("column t", f"the log's step {self.log.step:g} s is too long for the rig's {what} mode "
                                        f"({key}: |lambda h| = {z:.3g} with {substeps} {solver} substeps); log at the "
                                        f"spec's Ts or raise [simulation] plant_substeps")  # fmt: skip

    def _check_closed_loop(self) -> None:
        log, ts = self.log, self.spec.sample_time
        if abs(log.step - ts) > 1e-9 * ts:
            raise SpecError("column t", f"a closed-loop replay runs the controller at the spec's Ts = {ts:g} s; the log's "
                                        f"step is {log.step:g} s (log u for an open-loop replay at any step)")  # fmt: skip
        ref = self.loop.run(log.rows, cols=("xd",))[:, 0]
        if len(ref) < log.rows:
            raise SpecError("simulation", "the spec's own scenario stops before the log ends (a non-finite state)")
        scale = max(1.0, float(np.max(np.abs(ref))))
        worst = float(np.max(np.abs(ref - log.xd)))
        if worst > REFERENCE_TOLERANCE * scale:
            k = int(np.argmax(np.abs(ref - log.xd)))
            raise SpecError("column xd", f"the logged reference differs from the spec's [simulation] reference by "
                                         f"{worst:.3g} (row {k + 1}); the closed-loop replay runs the spec's reference: "
                                         f"set [simulation] reference to the log's, or log u")  # fmt: skip

    def _actuation(self, u, world) -> np.ndarray:
        """The plant's input of each sample: the loop's actuation of the controller's ``u`` --
        ``input_gain`` times u, then on the rig the [io] valve map (its symbolic definition)."""
        if world.get("delay_samples", 0.0) >= 1.0:
            raise SpecError("column u", "the loop delays u by delay_samples; an open-loop replay takes u as applied")
        v = world["input_gain"] * np.asarray(u, dtype=float)
        if not self.rig:
            return v
        io = self.loop.scenario.io
        sym = ca.SX.sym("u")
        env = {p.symbol: ca.DM(world[p.name]) for p in io.params}
        env[next(s for s in io.valve_expr.free_symbols if s.name == "u")] = sym
        fn = ca.Function("valve", [sym], [to_casadi(io.valve_expr, env)])
        return np.asarray(fn.map(len(v))(v.reshape(1, -1))).ravel()

    # ---- runs
    def world(self, values: dict) -> dict:
        """The loop's world parameters for ``values`` (``{name: value}`` of candidates and the
        initial state), the rig's initial pressures recomputed from the parameters they follow."""
        w = dict(self.base)
        w.update({k: float(v) for k, v in values.items()})
        if self.rig and any(k in values for k in _PRESSURE_INPUTS):
            w["pa0"], w["pb0"] = initial_pressures(w)
        return w

    def positions(self, values: dict) -> np.ndarray:
        """The model's position at every logged sample for ``values``; NaN from the sample where
        the run stopped (a non-finite state) on."""
        if inadmissible(self.work, values, self.base["Ts"] if self.log.open_loop else self.spec.sample_time):
            return np.full(self.log.rows, np.nan)  # not a plant the solver integrates: no positions
        w = self.world(values)
        if self.log.open_loop:
            x = self.loop.run_plant(self.u_plant, world=w)
        else:
            x = self.loop.run(self.log.rows, cols=("x",), world=w, ude_off_at=self.ude_off_at)[:, 0]
        if len(x) < self.log.rows:
            x = np.concatenate([x, np.full(self.log.rows - len(x), np.nan)])
        return x

    def describe(self) -> str:
        """How the replay runs, for fit.json and the report."""
        if self.log.open_loop:
            how = "open loop: the plant alone in C (<name>_plant_run), the logged u held over each step"
            how += ", through input_gain and the [io] valve map" if self.rig else ", times input_gain"
        else:
            how = ("closed loop: the generated controller and the plant in C (<name>_sim_run_cols) on the spec's "
                   "[simulation] reference (checked against the logged one); its cost is not smooth at small "
                   "scales, so the intervals are a local estimate -- log u where you can")  # fmt: skip
        return how + "; sensor noise off, from the log's first x with y0 = 0 unless fitted"
