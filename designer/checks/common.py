"""Checks every law shares: the nominal compensation (2) and the plant's input gain g."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from ..measured import Battery
from ..model import Model, discrete_system
from ..numeric import model_function
from ..numeric.operating import FLOAT32_ROUNDING, GRID_POINTS, enclosure, scan
from ..util.cache import json_cached
from .results import CheckResult, by_proof


def common_checks(model):
    """(a) and (g0): the compensation, cached under the design's structure, and f and g over the
    operating range at the spec's numbers."""
    def compute():
        return [check_compensation(model).as_dict()]

    cached = [CheckResult.from_dict(d) for d in json_cached("common", model.structure(), compute)]
    return cached + [check_g_nonzero(model)]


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
    return by_proof(
        "a", "compensation (2) in (1)", ok3 and ok4 and ok_spec,
        f"y' = tau + xd'' + w (3) and e1' = e2, e2' = tau + w (4) for general f, g and for the spec's "
        f"f = {f}, g = {g}{sat}", "the generated u_raw does not reduce (1) to (3)",
    )  # fmt: skip


def check_g_nonzero(model) -> CheckResult:
    """(g0): the compensation u = (tau + xd'' - f)/g needs f defined and g != 0 wherever the
    controller runs: over the operating range |x|, |y| <= ``[limits] input_max`` at the spec's
    parameter values (a tuned value keeping its sign).

    Violated by a counterexample on a grid over the range, evaluated in the step's precision
    (doubles; float's underflow and overflow in a float32 spec) by
    :func:`designer.numeric.operating.scan`: f or g not finite, f with a pole between grid points,
    g = 0 (an underflow included), g changing sign between neighbours (it vanishes, or is
    undefined, in between) or touching 0 between them; else proven by the parameters' signs (g is
    then non-zero for every x, y) or by an interval enclosure of g over the range that excludes 0;
    otherwise unproven (a warning).
    """
    spec = model.spec
    f, g = spec.plant.f, spec.plant.g
    x, y = spec.plant.symbols["x"], spec.plant.symbols["y"]
    m = spec.limits.input_max
    values = {spec.plant.symbols[n]: sp.Rational(v) for n, v in spec.plant.params.items()}
    box = {x: (-m, m), y: (-m, m)}
    rng = f"|x|, |y| <= {m:g} ([limits] input_max)"
    title = "f defined and g not vanishing"
    rounding = FLOAT32_ROUNDING if spec.precision == "float32" else None  # the step's own type
    bad_f = scan(f.xreplace(values), [x, y], box, signs=False, poles=True, rounding=rounding)
    if bad_f is not None:
        return CheckResult("g0", title, "error", status="violated",
                           message=f"f = {f} is {bad_f.describe()}: within the operating range {rng} the compensation "
                                   "(2) is undefined there and the step faults")  # fmt: skip
    g_nom = g.xreplace(values)
    # first numerically, as the step computes it: a g that is positive over the reals may still be
    # 0 there (exp(-x**2) underflows for |x| > 27; 1e-300*1e-300 is 0) or touch 0 between grid points
    bad_g = scan(g_nom, [x, y], box, rounding=rounding)
    if bad_g is not None:
        return CheckResult("g0", title, "error", status="violated",
                           message=f"g = {g} is {bad_g.describe()}: within the operating range {rng}, u = (tau + xd'' "
                                   "- f)/g is undefined there and the step faults (hold u, frozen state)")  # fmt: skip
    if g.is_zero is False or g.is_positive or g.is_negative:
        sign = "positive" if g.is_positive else "negative" if g.is_negative else "non-zero"
        return by_proof("g0", title, True, f"g = {g} is {sign} for every x, y (plant parameters keeping the sign of "
                                           f"their spec values); f is finite on a grid over {rng}")  # fmt: skip
    enc = enclosure(g_nom, box)
    if enc is not None and (enc[0] > 0 or enc[1] < 0):
        return by_proof("g0", title, True, f"g = {g} lies within [{enc[0]:.4g}, {enc[1]:.4g}] over {rng} (interval "
                                           "arithmetic at the spec's parameter values): it does not vanish; f is finite "
                                           "on a grid over the range")  # fmt: skip
    return CheckResult(
        "g0", title, "warning", status="unproven",
        message=f"UNPROVEN: cannot prove g = {g} != 0 over {rng}: no zero, sign change or non-finite value on a "
                f"{GRID_POINTS} x {GRID_POINTS} grid, but u = (tau + xd'' - f)/g is undefined wherever g = 0",
    )  # fmt: skip


#: the title of check (dif), by [differentiator] kind
DIFFERENTIATOR_TITLES = {"levant": "Levant differentiator", "high_gain": "high-gain observer"}


def _alone(model: Model, amplitude: float, w: float, seconds: float):
    """The generated differentiator (its own states, from the model's discrete system through
    casadi) driven by x(t) = amplitude sin(w t) at Ts: ``(max |y_hat - x'|`` over the second half,
    ``samples``)."""
    ts = model.spec.sample_time
    fn, z0 = model_function(model)
    j = [o.name for o in discrete_system(model).outputs].index("y_hat")
    n = int(round(seconds / ts))
    t = np.arange(n) * ts
    inputs = np.zeros((n, 6))
    inputs[:, 0] = amplitude * np.sin(w * t)
    inputs[:, 5] = 1
    sim = fn.mapaccum("dif_sim", n)
    _, outs = sim(z0, inputs.T)
    y_hat = np.asarray(outs)[j]
    err = np.abs(y_hat - amplitude * w * np.cos(w * t))[n // 2 :]
    return float(np.max(err)), n


def high_gain_response(ts: float, eps: float, alpha1: float, alpha2: float, w: float) -> complex:
    """H(e^{j w Ts}) of the forward-Euler high-gain observer, x -> y_hat = z1[k]:
    C (zI - Ad)^-1 Bd with Ad = I + Ts A, Bd = Ts B (A = [[-a1/eps, 1], [-a2/eps^2, 0]],
    B = [a1/eps, a2/eps^2], C = [0, 1])."""
    A = np.array([[-alpha1 / eps, 1.0], [-alpha2 / eps**2, 0.0]])
    B = np.array([alpha1 / eps, alpha2 / eps**2])
    z = np.exp(1j * w * ts)
    return complex(np.linalg.solve(z * np.eye(2) - (np.eye(2) + ts * A), ts * B)[1])


#: (dif)'s bounds in the loop when ``[requirements]`` states none: the velocity estimate's error
#: RMS at most half the velocity's, and its least-squares gain on the true velocity within 20 %
#: of 1 (a velocity estimated 28 % low damps the loop as a 28 % smaller gain would)
DIF_DEFAULTS = {"max_velocity_error_ratio": 0.5, "max_velocity_bias": 0.2}


def differentiator_check(model: Model, battery: Battery | None = None) -> CheckResult:
    """(dif): the differentiator, measured alone and in the closed loop.

    Alone: the generated differentiator (its own states, from the model's discrete system through
    casadi) is driven by x(t) = A sin(w t) at 2 Hz.  Levant's: |x''| = A w^2 = L/2, and its
    velocity error after convergence is compared with Levant's asymptotic accuracy of order
    lambda0 L Ts.  The high-gain observer's: its error after convergence is compared with
    A |H(e^{jwTs}) - jw|, H the transfer function of its Euler step (:func:`high_gain_response`):
    the generated observer must be the designed linear filter.  In the loop (with a [simulation]
    scenario): the scenario on the nominal plant with the sensing path -- the spec's sensor
    noise and, with [io], the ADC -- and once without the noise; over the second half
    RMS(y_hat - y)/RMS(y), the slope of y_hat on y, and TV(u) per second.  Graded, in both runs,
    against ``[requirements] max_velocity_error_ratio`` (the ratio) and ``max_velocity_bias``
    (|slope - 1|), each defaulting to :data:`DIF_DEFAULTS` when not stated.
    """
    d = model.spec.differentiator
    title = DIFFERENTIATOR_TITLES[d.kind]
    w = 2 * math.pi * 2.0  # a 2 Hz test signal
    alone = _high_gain_alone if d.kind == "high_gain" else _levant_alone
    ok, standard, msg, data = alone(model, w)
    data["kind"] = d.kind
    loop = differentiator_in_loop(battery) if battery is not None else None
    req = model.spec.requirements
    violated = False
    if loop is not None:
        data["closed_loop"] = loop
        runs_txt, graded, violated, thresholds = _graded_in_loop(loop, req)
        data["thresholds"] = thresholds
        msg += "; in the loop (the [simulation] scenario on the nominal plant, second half) " + runs_txt
        msg += "; worst of the runs: " + graded
    elif req.max_velocity_error_ratio is not None or req.max_velocity_bias is not None:
        return CheckResult("dif", title, "warning", status="unproven",
                           message=f"UNPROVEN: max_velocity_error_ratio and max_velocity_bias need a [simulation] "
                                   f"scenario to measure; {msg}",
                           data=data)  # fmt: skip
    if not ok or violated:
        return CheckResult("dif", title, "error", "VIOLATED: " + msg, data, status="violated")
    if not standard:
        return CheckResult("dif", title, "warning", msg, data, status="unproven")
    return CheckResult("dif", title, "pass", msg, data, status="measured")


def _high_gain_alone(model: Model, w: float):
    """``(ok, standard, msg, data)`` of the high-gain observer alone: its error against its Euler
    step's transfer function."""
    d = model.spec.differentiator
    ts = model.spec.sample_time
    A = 1e-2
    meas, _ = _alone(model, A, w, max(2.0, 40.0 * d.eps))
    pred = A * abs(high_gain_response(ts, d.eps, d.alpha1, d.alpha2, w) - 1j * w)
    ok = math.isfinite(meas) and abs(meas - pred) <= 1e-2 * pred + 1e-9 * A * w
    msg = (f"eps = {d.eps:g} s, alpha1 = {d.alpha1:g}, alpha2 = {d.alpha2:g}; alone, at Ts on A sin(wt) at 2 Hz: "
           f"max |y_hat - x'| = {meas:.4g} after convergence = {meas / (A * w):.3g} of A w; its Euler step's "
           f"transfer function predicts {pred:.4g} (pass within 1 %)")  # fmt: skip
    return ok, True, msg, {"max_velocity_error": meas, "predicted_velocity_error": pred, "test_velocity_amplitude": A * w}


def _levant_alone(model: Model, w: float):
    """``(ok, standard, msg, data)`` of Levant's differentiator alone: its error against its
    asymptotic accuracy lambda0 L Ts, its gains against the standard pair."""
    d = model.spec.differentiator
    ts = model.spec.sample_time
    A = d.L / (2 * w * w)
    meas, _ = _alone(model, A, w, 2.0)
    scale = d.lambda0 * d.L * ts
    standard = (d.lambda1, d.lambda0) == (1.5, 1.1)
    gains = ("lambda1 = 1.5, lambda0 = 1.1: Levant's standard pair, finite-time exact for |x''| <= L"
             if standard else f"lambda1 = {d.lambda1:g}, lambda0 = {d.lambda0:g} are not the standard pair (1.5, 1.1)")
    msg = (f"{gains}; alone, at Ts on A sin(wt) with |x''| = L/2: max |y_hat - x'| = {meas:.3g} after "
           f"convergence = {meas / scale:.2g} lambda0 L Ts (lambda0 L Ts = {scale:.3g}; pass below 20)")  # fmt: skip
    ok = math.isfinite(meas) and meas < 20 * scale + 1e-3 * A * w
    return ok, standard, msg, {"max_velocity_error": meas, "L_Ts": scale}


def _graded_in_loop(loop: dict, req):
    """``(runs, graded, violated, thresholds)`` of the loop's runs (:func:`differentiator_in_loop`):
    each in words, the worst of them graded in words against ``req`` (or :data:`DIF_DEFAULTS`),
    whether a bound is violated, and the bounds."""
    limit = req.max_velocity_error_ratio
    parts = []
    for key, label in (("noise", "with the sensing path"), ("no_noise", "without the noise")):
        r = loop.get(key)
        if r is not None:
            parts.append(f"{label}: RMS(y_hat - y)/RMS(y) = {r['velocity_error_ratio']:.3g}, y_hat ~ "
                         f"{r['slope']:.3g} y, TV(u) {r['tv_u_per_s']:.3g}/s")  # fmt: skip
    runs = [r for r in (loop.get("noise"), loop.get("no_noise")) if r is not None]
    worst = max(r["velocity_error_ratio"] for r in runs)
    # a slope that cannot be computed (y = 0 throughout) is no evidence of an unbiased estimate
    bias = max(abs(r["slope"] - 1.0) if math.isfinite(r["slope"]) else math.inf for r in runs)
    graded = []
    violated = False
    for name, value, stated in (("max_velocity_error_ratio", worst, limit),
                                ("max_velocity_bias", bias, req.max_velocity_bias)):  # fmt: skip
        bound = DIF_DEFAULTS[name] if stated is None else stated
        met = value <= bound
        violated = violated or not met
        graded.append(f"{'|slope - 1|' if name == 'max_velocity_bias' else 'ratio'} {value:.3g} against "
                      f"{name} <= {bound:g} ({'stated' if stated is not None else 'default'}): "
                      f"{'met' if met else 'VIOLATED'}")  # fmt: skip
    thresholds = {"max_velocity_error_ratio": limit if limit is not None else
                  DIF_DEFAULTS["max_velocity_error_ratio"],
                  "max_velocity_bias": req.max_velocity_bias if req.max_velocity_bias is not None else
                  DIF_DEFAULTS["max_velocity_bias"]}  # fmt: skip
    return "; ".join(parts), "; ".join(graded), violated, thresholds


def differentiator_in_loop(battery: Battery):
    """The differentiator in the closed loop of the battery's scenario (None without one)."""
    sim = battery.spec.simulation
    if sim is None:
        return None
    loop = battery.loop
    n = loop.samples(sim.duration)
    out = {}
    cases = [("no_noise", {"noise": 0.0})] + ([("noise", {})] if battery.noise else [])
    for key, world in cases:
        log = loop.run(n, cols=("y", "y_hat", "u"), world={"x0": sim.x0, "y0": sim.y0, **world})
        half = log[len(log) // 2 :]
        y, yh = half[:, 0], half[:, 1]
        ry = float(np.sqrt(np.mean(y * y)))
        out[key] = {
            "velocity_error_ratio": float(np.sqrt(np.mean((yh - y) ** 2))) / ry if ry > 0 else float("inf"),
            "slope": float(np.dot(yh, y) / np.dot(y, y)) if ry > 0 else float("nan"),
            "tv_u_per_s": float(np.sum(np.abs(np.diff(log[:, 2])))) / (len(log) * battery.ts),
        }
    return out
