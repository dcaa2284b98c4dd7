"""The simulated world of a spec's [simulation] section, as symbolic systems.

Each piece is lowered through the same IR and printers as the controller:

* ``reference``: x_d(t) and its first two derivatives, differentiated symbolically;
* ``observe``: the true position and velocity in the controller's frame, from the plant state;
* ``plant``: the true plant advanced by one forward-Euler step of Ts (what the plant FMU
  steps), either the nominal form x' = y, y' = f(x, y) + g(x, y) u + w with the *true* f, g and parameters
  ([simulation.plant], which may differ from the nominal ones the controller compensates), or
  the pneumatic rig of :mod:`designer.plants.pneumatic` driven by the valve volts.  Its external
  disturbance is ``dist_scale * w(t, x, y) + test_amp * sin(test_omega * t) + test_step *
  [t > test_step_time]``: the spec's w and the measured battery's test signals
  (:data:`designer.symbolic.names.TEST_SIGNALS`), all run-time parameters of one compiled loop;
* ``plant_rates``: the same plant's state derivatives (and w_ext, acc) at (t, state, u), from
  which the loops integrate the plant between samples with the controller's u held: the run-time
  world parameters ``plant_substeps`` steps of forward Euler (``plant_rk4`` = 0) or of classical
  RK4 per sample ([simulation] plant_solver, plant_substeps), w evaluated at the stage times;
* ``lumped``: the disturbance w as the design model (1) sees it, acc - f_nom - g_nom u, which
  is what w_hat estimates (it includes every model error, not only the external w);
* with [io], ``sensor``: the position sensor's volts (noise and ADC quantisation are added by
  the loop), and the controller-side maps of :mod:`designer.lowering.io`.
"""

from __future__ import annotations

import sympy as sp

import dataclasses

from ..ir import ExampleRun, OutputField, ParamField, Scenario
from ..laws.base import Param, Signal, State
from ..model import Input
from ..model.world import disturbance_with_tests, nominal_world
from ..plants import build_pneumatic
from ..spec import Spec
from ..spec.uncertainty import MAX_DELAY_SAMPLES
from ..symbolic.names import LOOP_KNOBS
from .io import build_io, reference_ir
from .step import lower_system

__all__ = ["build_scenario", "example_run", "EXAMPLE_DURATION"]

#: how long the example program runs a spec without [simulation], s
EXAMPLE_DURATION = 1.0


def _world_params(sc: Scenario, spec: Spec) -> list[ParamField]:
    """The simulated world's run-time parameters: plant, nominal model, [io], noise, ADC, knobs."""
    seen, out = set(), []
    irs = [sc.plant_ir, sc.lumped_ir] + ([sc.sensor_ir] if sc.sensor_ir else [])
    for ir in irs:
        for p in ir.params:
            if p.name not in seen:
                seen.add(p.name)
                out.append(p)
    if sc.io is not None:
        for p in sc.io.params:
            if p.name not in seen:
                seen.add(p.name)
                out.append(ParamField(p.name, p.value, p.doc))
    sim = spec.simulation
    out.append(ParamField("noise", sim.sensor_noise, "RMS sensor noise (V with [io], else m)"))
    out.append(ParamField("plant_substeps", float(sim.plant_substeps), "plant solver steps per sample (u held)"))
    out.append(ParamField("plant_rk4", 1.0 if sim.plant_solver == "rk4" else 0.0,
                          "plant solver: 1 classical RK4, 0 forward Euler"))  # fmt: skip
    out += [ParamField(name, value, doc) for name, value, doc in LOOP_KNOBS]
    if spec.io is not None:
        out += [ParamField("adc_levels", float(2 ** spec.io.adc_bits), "ADC levels, 2^adc_bits"),
                ParamField("adc_volts_min", spec.io.adc_volts_min, "ADC range, V"),
                ParamField("adc_volts_max", spec.io.adc_volts_max, "ADC range, V")]  # fmt: skip
    return out


def _sig(name, expr, doc):
    return Signal(name, sp.Symbol(name, real=True), expr, doc)


def build_scenario(spec: Spec) -> Scenario:
    """The world of ``spec``'s [simulation] section, each system lowered (module docstring)."""
    sim = spec.simulation
    if sim is None:
        raise ValueError("the spec has no [simulation] section")
    t = sim.t
    ts = sp.Symbol("Ts", positive=True)
    u = sp.Symbol("u", real=True)
    x, y = sp.Symbol("x", real=True), sp.Symbol("y", real=True)
    params = [Param("Ts", ts, spec.sample_time, "sample time: the controller's period, the plant's u held over it, s"),
              Param("x0", sp.Symbol("x0", real=True), sim.x0, "initial position (controller frame)"),
              Param("y0", sp.Symbol("y0", real=True), sim.y0, "initial velocity")]  # fmt: skip
    io = build_io(spec) if spec.io is not None else None
    w_expr, test_params = disturbance_with_tests(sim.disturbance, t)
    params += test_params
    if sim.plant_model == "pneumatic":
        volts = sp.Symbol("u", real=True)  # the rig's input is the valve command
        states, signals, rig_params, position, velocity, acc = build_pneumatic(
            sim.pneumatic, volts, t, w_expr, sp.Float(spec.io.position_offset))
        params += rig_params
        w_ext = next(s.symbol for s in signals if s.name == "w_ext")
    else:
        params += [Param(n, sim.plant.symbols[n], v, "true plant parameter") for n, v in sim.plant.params.items()]
        w = _sig("w_ext", w_expr, "external disturbance w(t, x, y) and the test signals")
        a = _sig("acc", sim.plant.f + sim.plant.g * u + w.symbol, "acceleration of the true plant")
        states = [State("x", x, params[1].symbol, "position", rate=y),
                  State("y", y, params[2].symbol, "velocity", rate=a.symbol)]  # fmt: skip
        signals, position, velocity, acc, w_ext = [w, a], x, y, a.symbol, w.symbol
    plant_inputs = [Input("t", t, "real", "time, s"), Input("u", u, "real", "plant input")]
    plant_outputs = [OutputField("w_ext", w_ext, "external disturbance"), OutputField("acc", acc, "acceleration")]
    plant_ir = lower_system(
        name=f"{spec.name}_plant", dtype="double", inputs=plant_inputs, params=params, states=states, signals=signals,
        outputs=plant_outputs, constants=[], ts=ts,
    )  # fmt: skip
    rates, rate_signals = [], list(signals)
    taken = {s.symbol for s in signals} | {st.symbol for st in states}
    for st in states:
        if st.rate in taken:  # already a state or a named signal
            rates.append(OutputField(st.name, st.rate, f"d{st.name}/dt"))
        else:  # the rig's chambers and spool: d_<state> (no rig parameter has that name)
            r = _sig(f"d_{st.name}", st.rate, f"d{st.name}/dt")
            assert r.symbol not in taken, r.name
            rates.append(OutputField(st.name, r.symbol, r.doc))
            rate_signals.append(r)
    plant_rates_ir = lower_system(
        name=f"{spec.name}_plant_rates", dtype="double", inputs=plant_inputs, params=params, states=states,
        signals=rate_signals, outputs=rates + plant_outputs, constants=[], ts=ts, advance=False,
    )  # fmt: skip
    pos, vel = _sig("x_true", position, "position, controller frame"), _sig("y_true", velocity, "velocity")
    observe_ir = lower_system(
        name=f"{spec.name}_observe", dtype="double", inputs=[], params=params, states=states, signals=[pos, vel],
        outputs=[OutputField("x", pos.symbol, pos.doc), OutputField("y", vel.symbol, vel.doc)], constants=[], ts=ts,
        advance=False,
    )  # fmt: skip
    # the lumped w of (1) relative to the NOMINAL model the controller compensates
    nom = {n: sp.Symbol(f"nom_{n}", real=True) for n in spec.plant.params}
    nom_params = [Param(f"nom_{n}", nom[n], v, "nominal plant parameter") for n, v in spec.plant.params.items()]
    xs, ys, us, accs = (sp.Symbol(n, real=True) for n in ("xm", "ym", "um", "accm"))
    sub = {spec.plant.symbols[n]: nom[n] for n in spec.plant.params}
    sub.update({sp.Symbol("x", real=True): xs, sp.Symbol("y", real=True): ys})
    fn, gn = spec.plant.f.xreplace(sub), spec.plant.g.xreplace(sub)
    wl = _sig("w_lumped", accs - fn - gn * us, "w of (1): acc - f_nom - g_nom u")
    lumped_ir = lower_system(
        name=f"{spec.name}_lumped", dtype="double",
        inputs=[Input("xm", xs, "real", "x"), Input("ym", ys, "real", "y"), Input("um", us, "real", "u"),
                Input("accm", accs, "real", "acc")],
        params=nom_params, states=[], signals=[wl], outputs=[OutputField("w", wl.symbol, wl.doc)], constants=[], ts=ts,
    )  # fmt: skip
    sensor_ir = volts = None
    if io is not None:
        P = {p.name: p.symbol for p in io.params}
        volts = _sig("v_sensor",
                     P["io_sensor_volts_min"] + (xs + P["io_position_offset"])
                     * (P["io_sensor_volts_max"] - P["io_sensor_volts_min"]) / P["io_stroke"],
                     "sensor volts of the true position (before noise and ADC)")  # fmt: skip
        sensor_ir = lower_system(
            name=f"{spec.name}_sensor", dtype="double", inputs=[Input("xm", xs, "real", "true x")], params=io.params,
            states=[], signals=[volts], outputs=[OutputField("volts", volts.symbol, volts.doc)], constants=[], ts=ts,
        )  # fmt: skip
    xd = (sim.reference, sp.diff(sim.reference, t), sp.diff(sim.reference, t, 2))
    sc = Scenario(reference_ir=reference_ir(spec.name, sim.reference, t), observe_ir=observe_ir, plant_ir=plant_ir,
                  lumped_ir=lumped_ir, sensor_ir=sensor_ir, sensor_expr=volts.expr if volts is not None else None,
                  io=io, t=t, u=u, states=states, signals=signals, position=position, velocity=velocity, xd=xd,
                  params=params, max_delay=MAX_DELAY_SAMPLES, valve=sim.plant_model == "pneumatic",
                  seed=int(sim.seed), plant_rates_ir=plant_rates_ir)  # fmt: skip
    sc.world_params = _world_params(sc, spec)
    return sc


def example_run(spec: Spec) -> ExampleRun:
    """The run of ``spec``'s example program (``<name>_example.c``): the nominal plant of [plant]
    by forward Euler at Ts -- the world the checks run on -- with [simulation]'s reference,
    disturbance, x0, y0 and duration; without [simulation], from the first [check] initial error
    for :data:`EXAMPLE_DURATION` (the reference 0: x0 is that error)."""
    sim = spec.simulation
    if sim is not None:
        duration, (x0, y0) = sim.duration, (sim.x0, sim.y0)
    else:
        duration, (x0, y0) = EXAMPLE_DURATION, spec.check.initial_errors[0]
    world = nominal_world(spec, duration)
    world = dataclasses.replace(world, simulation=dataclasses.replace(world.simulation, x0=float(x0), y0=float(y0)))
    plant = world.simulation.plant
    given = ", ".join(f"{n} = {v:g}" for n, v in plant.params.items())
    text = f"f = {plant.f}, g = {plant.g}" + (f" with {given}" if given else "")
    return ExampleRun(build_scenario(world), float(duration), text, str(world.simulation.reference),
                      str(world.simulation.disturbance))
