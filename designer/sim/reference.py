"""A high-accuracy continuous-time reference of the closed loop, to measure the plant solver's error.

The controller is still sampled at Ts (zero-order hold on u, as on the board), with the same
sensor chain ([io] scaling, ADC, the same noise samples), but the true plant is integrated
between samples by casadi's fixed-step Runge-Kutta integrator ('rk', four stages,
:data:`SUBSTEPS` elements per step of the loop's plant solver, so at least 4x finer: RK4's error
is then at least 256x smaller) instead of the loop's [simulation] plant_solver.
:func:`plant_convergence` measures the loop's e1 RMS with the plant step halved.  The controller comes
from the model's discrete system through casadi (:func:`designer.numeric.model_function`), not
from the printed code, so this run is also independent of the printers.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp

from ..engine import PLANT_ERROR, Loop, plant_error
from ..numeric import model_function, to_casadi

SUBSTEPS = 4  # RK4 elements per sample per loop substep: at least 4x finer than the loop's plant step
MAX_REFERENCE_SAMPLES = 100_000  # longer runs: the reference covers their first 10 s at 1e-4 s
REFERENCE_CHUNK = 2_000  # samples per casadi mapaccum, chained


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
    elements = SUBSTEPS * max(1, int(model.spec.simulation.plant_substeps))
    plant = ca.integrator("plant", "rk", dae, 0.0, ts, {"number_of_finite_elements": elements, "simplify": True})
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
    # casadi builds a mapaccum in time linear in its length (0.7 s for 1e5 samples): a short one,
    # chained, evaluates the same steps for a hundredth of that
    chunk = min(n, REFERENCE_CHUNK)
    sim = step.mapaccum("loop_sim", chunk)
    t = np.arange(n) * ts
    udes = (t < ude_off_at).astype(float)
    rng = lb.python_modules()[1]._Rng(int(spec.simulation.seed))
    noises = np.array([rng.gauss() for _ in range(n)]) if spec.simulation.sensor_noise != 0.0 else np.zeros(n)
    init = {p.symbol: float(p.value) for p in sc.params}
    x0 = [float(sp.sympify(st.init).subs(init)) for st in sc.states] + [0.0]
    x0 = np.concatenate([x0, z0[:nz]])
    noises = np.concatenate([noises, np.zeros(-n % chunk)])  # the last chunk's tail is cut below
    udes = np.concatenate([udes, np.zeros(-n % chunk)])
    parts = []
    state = x0
    for i in range(0, n, chunk):
        states, *outs = sim(state, noises[i : i + chunk].reshape(1, -1), udes[i : i + chunk].reshape(1, -1))
        state = np.asarray(states)[:, -1]
        parts.append(np.vstack([np.asarray(o) for o in outs]))
    xs_, ys_, us_ = np.hstack(parts)[:, :n]
    return t, xs_, ys_, us_


def _rel_change(a, b):
    """|a - b| / |b| (0 when both are 0)."""
    return abs(a - b) / abs(b) if b != 0 else (0.0 if a == 0 else math.inf)


def _rel_or_none(a, b):
    return _rel_change(a, b) if None not in (a, b) else None


def _rms(e, mask):
    return float(np.sqrt(np.mean(e[mask] ** 2))) if mask.any() else None


def plant_convergence(lp: Loop, log, ude_off_at=np.inf, windows=None) -> dict:
    """How much the loop's e1 RMS moves when the plant step is halved (plant_substeps doubled).

    Two figures, as the closed loop of a sliding-mode controller with quantised sensing is
    sensitive to any perturbation: ``replay`` feeds the log's own plant input u_plant to the
    plant alone at N and 2N substeps (the solver's error alone; at N the replay is the loop's x
    bit for bit; the true x - x_d of the two), ``closed_loop`` runs the loop again at 2N; ``other_seed`` runs it at N with the
    next noise seed -- the size of a change that has nothing to do with the solver.  ``windows``:
    name -> (t0, t1) of extra e1 RMS windows (the experiment's phases)."""
    col = lp.col
    spec = lp.spec
    n_sub = int(spec.simulation.plant_substeps)
    twice = {"plant_substeps": float(2 * n_sub)}
    t, xd = log[:, col["t"]], log[:, col["xd"]]
    e1 = plant_error(log, lp.columns)  # the plant's x - x_d, not the controller's e1
    m = len(log)
    x2 = lp.run_plant(log[:, col["u_plant"]], world=twice)
    k = min(len(x2), m)
    e1_true = log[:k, col["x"]] - xd[:k]  # the replays compare the true position, not the measured one
    e1_replay = x2[:k] - xd[:k]
    closed = lp.run(m, cols=("t", PLANT_ERROR), ude_off_at=ude_off_at, world=twice)
    seed = lp.run(m, cols=("t", PLANT_ERROR), ude_off_at=ude_off_at, seed=int(lp.seed) + 1)
    wins = {"run": (-np.inf, np.inf), **(windows or {})}
    out = {"plant_solver": spec.simulation.plant_solver, "plant_substeps": n_sub,
           "max_abs_x_change_halving_replay": float(np.max(np.abs(x2[:k] - log[:k, col["x"]])))}  # fmt: skip
    for name, (t0, t1) in wins.items():
        suffix = "" if name == "run" else f"_{name}"
        base = _rms(e1, (t >= t0) & (t < t1))
        rep = _rel_or_none(_rms(e1_replay, (t[:k] >= t0) & (t[:k] < t1)), _rms(e1_true, (t[:k] >= t0) & (t[:k] < t1)))
        cl = _rms(closed[:, 1], (closed[:, 0] >= t0) & (closed[:, 0] < t1))
        sd = _rms(seed[:, 1], (seed[:, 0] >= t0) & (seed[:, 0] < t1))
        out[f"e1_rms{suffix}"] = base
        out[f"e1_rms{suffix}_change_halving_replay"] = rep
        out[f"e1_rms{suffix}_change_halving_closed_loop"] = _rel_or_none(cl, base)
        out[f"e1_rms{suffix}_change_other_seed"] = _rel_or_none(sd, base)
    return out
