"""A high-accuracy continuous-time reference of the closed loop, to measure Euler's error.

The controller is still sampled at Ts (zero-order hold on u, as on the board), with the same
sensor chain ([io] scaling, ADC, the same noise samples), but the true plant is integrated
between samples by casadi's fixed-step Runge-Kutta integrator ('rk', four stages,
:data:`SUBSTEPS` elements per sample) instead of one forward-Euler step.  The controller comes
from the model's discrete system through casadi (:func:`designer.numeric.model_function`), not
from the printed code, so this run is also independent of the printers.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from ..engine import Loop
from ..numeric import model_function, to_casadi

SUBSTEPS = 8  # RK4 elements per sample: local error ~ (Ts/8)^5 per element
MAX_REFERENCE_SAMPLES = 100_000  # longer runs: the reference covers their first 10 s at 1e-4 s


def _plant_env(sc, xs, u):
    """casadi values of the plant's signals over the state vector ``xs`` (clock last)."""
    env = {st.symbol: xs[i] for i, st in enumerate(sc.states)}
    env[sc.t] = xs[len(sc.states)]
    env[sc.u] = u
    env.update({p.symbol: ca.DM(float(p.value)) for p in sc.params})
    for s in sc.signals:
        env[s.symbol] = to_casadi(s.expr, env)
    return env


def reference_run(lb: Loop, n, ude_off_at=np.inf):
    """(t, x, y, u) of the loop with the plant integrated by RK4 over at most
    :data:`MAX_REFERENCE_SAMPLES` samples."""
    model, sc = lb.model, lb.scenario
    n = min(n, MAX_REFERENCE_SAMPLES)
    ctrl, z0 = model_function(model)
    ts = model.spec.sample_time
    ns = len(sc.states)
    xs = ca.SX.sym("xs", ns + 1)  # the plant's states and an absolute clock (w(t) sees real time)
    u = ca.SX.sym("u")
    env = _plant_env(sc, xs, u)
    rates = [to_casadi(st.rate, env) for st in sc.states]
    dae = {"x": xs, "p": u, "ode": ca.vertcat(*rates, 1.0)}
    plant = ca.integrator("plant", "rk", dae, 0.0, ts, {"number_of_finite_elements": SUBSTEPS, "simplify": True})
    tsym = ca.SX.sym("t")
    xd = [to_casadi(e, {sc.t: tsym}) for e in sc.xd]
    nz = ctrl.size1_in(0)
    X = ca.SX.sym("X", ns + 1 + nz)
    noise, ude = ca.SX.sym("noise"), ca.SX.sym("ude")
    penv = _plant_env(sc, X[: ns + 1], ca.SX(0))
    x_true, y_true = to_casadi(sc.position, penv), to_casadi(sc.velocity, penv)
    world = {p.symbol: ca.DM(float(p.value)) for p in (sc.io.params if sc.io else [])}
    spec = model.spec
    if sc.io is not None:
        io = spec.io
        venv = {**world, sp.Symbol("xm", real=True): x_true}
        volts = to_casadi(sc.sensor_expr, venv) + spec.simulation.sensor_noise * noise
        q = (io.adc_volts_max - io.adc_volts_min) / 2.0**io.adc_bits
        code = ca.fmin(ca.fmax(ca.floor((volts - io.adc_volts_min) / q + 0.5), 0.0), 2.0**io.adc_bits - 1.0)
        x_meas = to_casadi(sc.io.position_expr, {**world, sp.Symbol("volts", real=True): io.adc_volts_min + code * q})
    else:
        x_meas = x_true + spec.simulation.sensor_noise * noise
    inp = ca.vertcat(x_meas, y_true, *[ca.substitute(e, tsym, X[ns]) for e in xd], ude)
    z_next, outs = ctrl(X[ns + 1 :], inp)
    u_k = outs[0]
    if sc.valve:
        u_plant = to_casadi(sc.io.valve_expr, {**world, sp.Symbol("u", real=True): u_k})
    else:
        u_plant = u_k
    xf = plant(x0=X[: ns + 1], p=u_plant)["xf"]
    step = ca.Function("loop", [X, noise, ude], [ca.vertcat(xf, z_next), x_true, y_true, u_k])
    sim = step.mapaccum("loop_sim", n)
    t = np.arange(n) * ts
    udes = (t < ude_off_at).astype(float)
    rng = lb.python_modules()[1]._Rng(int(spec.simulation.seed))
    noises = np.array([rng.gauss() for _ in range(n)]) if spec.simulation.sensor_noise != 0.0 else np.zeros(n)
    init = {p.symbol: float(p.value) for p in sc.params}
    x0 = [float(sp.sympify(st.init).subs(init)) for st in sc.states] + [0.0]
    x0 = np.concatenate([x0, z0[:nz]])
    _, xs_, ys_, us_ = sim(x0, noises.reshape(1, -1), udes.reshape(1, -1))
    return t, np.asarray(xs_).ravel(), np.asarray(ys_).ravel(), np.asarray(us_).ravel()
