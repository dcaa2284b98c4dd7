"""A high-accuracy continuous-time reference of the closed loop, to measure Euler's error.

The controller is still sampled at Ts (zero-order hold on u, as on the board), but the true
plant is integrated between samples by casadi's fixed-step Runge-Kutta integrator ('rk', four
stages, :data:`SUBSTEPS` elements per sample) instead of one forward-Euler step.  The controller
comes from the model's signals through casadi (:func:`designer.verify.model_function`), not from
the printed code, so this run is also independent of the printers.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..casadi_bridge import to_casadi
from ..verify import model_function

SUBSTEPS = 8  # RK4 elements per sample: local error ~ (Ts/8)^5 per element


def reference_run(model, scenario, n, ude_off_at=np.inf):
    """(t, x, y, u) of the loop with the plant integrated by RK4; n samples."""
    ctrl, z0 = model_function(model)
    ts = model.spec.sample_time
    sc = scenario
    xs = ca.SX.sym("xs", 3)  # x, y and absolute time (a clock state, so w(t) sees real time)
    u = ca.SX.sym("u")
    env = {sc.x: xs[0], sc.y: xs[1], sc.t: xs[2], sc.u: u}
    env.update({p.symbol: ca.DM(p.value) for p in sc.params})
    acc = to_casadi(sc.acceleration, env)
    dae = {"x": xs, "p": u, "ode": ca.vertcat(xs[1], acc, 1.0)}
    plant = ca.integrator("plant", "rk", dae, 0.0, ts, {"number_of_finite_elements": SUBSTEPS, "simplify": True})
    tsym = ca.SX.sym("t")
    xd = [to_casadi(e, {sc.t: tsym}) for e in sc.xd]
    nz = ctrl.size1_in(0)
    X = ca.SX.sym("X", 3 + nz)  # x, y, t, controller states
    ude = ca.SX.sym("ude")
    inp = ca.vertcat(X[0], X[1], *[ca.substitute(e, tsym, X[2]) for e in xd], ude)
    z_next, outs = ctrl(X[3:], inp)
    u_k = outs[0]
    xf = plant(x0=X[:3], p=u_k)["xf"]
    step = ca.Function("loop", [X, ude], [ca.vertcat(xf, z_next), u_k])
    sim = step.mapaccum("loop_sim", n)
    t = np.arange(n) * ts
    udes = (t < ude_off_at).astype(float)
    x0 = np.concatenate([[sc.spec.simulation.x0, sc.spec.simulation.y0, 0.0], z0[:nz]])
    traj, us = sim(x0, udes.reshape(1, -1))
    traj = np.asarray(traj)
    states = np.column_stack([x0[:2], traj[:2, :-1]]).T  # state at sample k (before the step)
    return t, states[:, 0], states[:, 1], np.asarray(us).ravel()
