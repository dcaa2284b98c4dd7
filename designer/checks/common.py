"""Checks every law shares: the nominal compensation (2) and the plant's input gain g."""

from __future__ import annotations

import dataclasses

import sympy as sp

from .. import nominal
from . import CheckResult


def common_checks(model):
    return [check_compensation(model), check_g_nonzero(model)]


def check_compensation(model) -> CheckResult:
    """(a): (2) in (1) gives (3), and in error coordinates (4) -- for general f, g and the spec's."""
    x, y = model.sym("x"), model.sym("y")
    xd_dot, xd_ddot = model.sym("xd_dot"), model.sym("xd_ddot")
    tau, w = sp.Symbol("tau", real=True), sp.Symbol("w", real=True)
    F, G = sp.Function("f")(x, y), sp.Function("g")(x, y)
    u_general = -(F - tau - xd_ddot) / G  # (2) as printed in the paper
    ydot = F + G * u_general + w  # (1)
    ok3 = sp.simplify(ydot - (tau + xd_ddot + w)) == 0  # (3)
    ok4 = sp.simplify((ydot - xd_ddot) - (tau + w)) == 0 and sp.simplify((y - xd_dot) - model.expand(model.e2)) == 0
    f, g = model.plant_fg()
    u_spec = model.expand(model.sym("u_raw"), keep={model.sym("tau")})
    ydot_spec = f + g * u_spec + w
    ok_spec = sp.simplify(ydot_spec - (model.sym("tau") + xd_ddot + w)) == 0
    sat = " (while u is not saturated)" if model.spec.actuator is not None else ""
    if ok3 and ok4 and ok_spec:
        return CheckResult(
            "a", "compensation (2) in (1)", "pass",
            f"y' = tau + xd'' + w (3) and e1' = e2, e2' = tau + w (4) for general f, g and for the spec's "
            f"f = {f}, g = {g}{sat}",
        )  # fmt: skip
    return CheckResult("a", "compensation (2) in (1)", "error", "the generated u_raw does not reduce (1) to (3)")


def check_g_nonzero(model) -> CheckResult:
    """The compensation divides by g: prove g != 0 (params keep the sign of their spec values)."""
    g = model.spec.plant.g
    if g.is_zero is False or g.is_positive or g.is_negative:
        return CheckResult(
            "g0", "g does not vanish", "pass",
            f"g = {g} is {'positive' if g.is_positive else 'negative' if g.is_negative else 'non-zero'} "
            "for every x, y (plant parameters keeping the sign of their spec values)",
        )  # fmt: skip
    return CheckResult(
        "g0", "g does not vanish", "warning",
        f"cannot prove g = {g} != 0 for every x, y; u = (tau + xd'' - f)/g is undefined where g = 0",
    )  # fmt: skip


def nominal_loop_check(model) -> CheckResult:
    """(l.sim): the nominal loop simulated from several initial errors (w = 0, Euler at Ts)."""
    cs = model.spec.check
    runs = nominal.simulate(model, cs.initial_errors, cs.duration, cs.tolerance)
    kinds = [r.kind for r in runs]
    parts = []
    for r in runs:
        e0 = f"e(0) = ({r.e0[0]:g}, {r.e0[1]:g})"
        if r.kind == "converged":
            parts.append(f"{e0}: converged, |e1| < {r.amplitude:.2g}")
        elif r.kind == "decaying":
            parts.append(f"{e0}: still decaying, |e1| {r.amplitude:.2g} (x{r.growth:.2g} over the last "
                         f"{cs.duration / nominal.N_WINDOWS:g} s)")  # fmt: skip
        elif r.kind == "diverges":
            parts.append(f"{e0}: diverges")
        elif r.kind == "stalled":
            parts.append(f"{e0}: stalled, |e1| stays at {r.amplitude:.2g}")
        else:
            parts.append(f"{e0}: {r.kind}, amplitude {r.amplitude:.2g} at {r.frequency_hz:.2g} Hz")
    if "diverges" in kinds or "growing" in kinds:
        sev = "error"
    elif "limit cycle" in kinds or "stalled" in kinds:
        sev = "warning"
    else:
        sev = "pass"
    msg = f"{cs.duration:g} s, tolerance {cs.tolerance:g}*|e(0)|: " + "; ".join(parts)
    data = {"runs": [dataclasses.asdict(r) | {"e1": None} for r in runs]}
    return CheckResult("l.sim", "nominal loop, simulated", sev, msg, data)


def differentiator_check(model) -> CheckResult:
    """(dif): the Levant differentiator's gains, and its accuracy measured at Ts.

    The generated differentiator (its own states, from the model's discrete system through
    casadi) is driven by x(t) = A sin(w t) with |x''| = A w^2 = L/2, and its velocity error after
    convergence is compared with Levant's asymptotic accuracy of order lambda0 L Ts.
    """
    import math

    import numpy as np

    from ..verify import model_function, output_names

    d = model.spec.differentiator
    ts = model.spec.sample_time
    fn, z0 = model_function(model)
    names = output_names(model)
    j = names.index("y_hat")
    w = 2 * math.pi * 2.0  # a 2 Hz test signal
    A = d.L / (2 * w * w)
    n = int(round(2.0 / ts))
    t = np.arange(n) * ts
    inputs = np.zeros((n, 6))
    inputs[:, 0] = A * np.sin(w * t)
    inputs[:, 5] = 1
    sim = fn.mapaccum("dif_sim", n)
    _, outs = sim(z0, inputs.T)
    y_hat = np.asarray(outs)[j]
    err = np.abs(y_hat - A * w * np.cos(w * t))[n // 2 :]
    meas = float(np.max(err))
    scale = d.lambda0 * d.L * ts
    standard = (d.lambda1, d.lambda0) == (1.5, 1.1)
    gains = ("lambda1 = 1.5, lambda0 = 1.1: Levant's standard pair, finite-time exact for |x''| <= L"
             if standard else f"lambda1 = {d.lambda1:g}, lambda0 = {d.lambda0:g} are not the standard pair (1.5, 1.1)")
    msg = (f"{gains}; measured at Ts on A sin(wt) with |x''| = L/2: max |y_hat - x'| = {meas:.3g} after "
           f"convergence = {meas / scale:.2g} lambda0 L Ts (lambda0 L Ts = {scale:.3g}; pass below 20)")  # fmt: skip
    ok = math.isfinite(meas) and meas < 20 * scale + 1e-3 * A * w
    sev = "pass" if ok and standard else ("warning" if ok else "error")
    return CheckResult("dif", "Levant differentiator", sev, msg, {"max_velocity_error": meas, "L_Ts": scale})
