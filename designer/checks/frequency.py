"""The frequency-response, margin and requirement checks of ``designer check``, after (a)-(l.sim).

=============  =================================================================  =====================
id             what it reports                                                    severity / status
=============  =================================================================  =====================
fr             Gf bandwidth, estimation error |E(jw)| at the disturbance          warning if Euler
               frequencies (paper's E and the linearised loop), u_n transient,    departs > 10 % in the
               w_hat overshoot, Euler vs continuous estimator at Ts               passband; proven
m              p = q: margins of the linear loop (continuous, sampled, sampled +  p = q: error unstable
               one-sample delay), proven.  Always the measured loop at gain       sampled, proven;
               factors x0.5 and x2 and one extra sample of delay (or the          error when a measured
               [requirements] margins: 0 dB / 0 s drop a point), with the frozen  point fails (the
               linear margins beside                                              nominal world's
                                                                                  defaults unless
                                                                                  relaxed), measured
df             describing-function limit cycles, simulated from the prediction    error: a predicted
                                                                                  cycle sustains;
                                                                                  measured
req.<name>     each stated [requirements] threshold, judged on the worst of the   error if violated
               linear and the measured figures
=============  =================================================================  =====================

The paper's (T, k) trade-off claims are judged by ``designer claims`` and ``designer analyze``:
they are statements about the paper, not conditions on the design.
"""

from __future__ import annotations

import math

from ..analysis import core, describing
from ..analysis.requirements import requirement_figures
from ..measured.battery import cycle_bound
from ..measured.robustness import margin_points, measured_robustness
from ..util.numbers import number
from .results import CheckResult

EULER_DEPARTURE_WARN = 0.10


def _f(x):
    return "n/a" if isinstance(x, float) and math.isnan(x) else number(x, missing="n/a")


def analysis_checks(model, results=(), linear=None, battery=None, measured=None, points=None, hb=None) -> list:
    """The checks of this module; ``results`` are the checks run before (the describing-function
    check reads (l.sim) from them), ``linear`` the linear analysis (None where it does not
    apply), ``battery``/``measured`` the measured battery and its runs (None: it could not run)."""
    out = []
    if linear is not None:
        out.append(frequency_response(model, linear))
    out.append(stability_margins(model, linear, battery, points))
    if linear is not None:
        out.append(describing_function_cycles(model, results, battery, hb))
    out += requirement_checks(model, linear, battery, measured, list(results) + out)
    return out


def frequency_response(model, res) -> CheckResult:
    """(fr): the estimator's frequency response at the spec's numbers."""
    est = res["estimation_error_gain"]
    errs = ", ".join(
        f"w = {_f(e['omega'])} rad/s: |E| = {_f(e['gain'])} (linearised loop {_f(e['closed_loop_gain'])})" for e in est
    )
    d = res["discretisation"]["estimator"]
    eu, zo, tu = (d[f"{k}_departure_max"]["relative_error"] for k in ("euler", "zoh", "tustin"))
    peak = res["un_transient_peak"]
    peak_txt = _f(peak) if peak is not None and math.isfinite(peak) else "unbounded (the linearised loop is unstable)"
    msg = (
        f"Gf bandwidth {_f(res['bandwidth_rad_s'])} rad/s; estimation error {errs}; linear u_n peak {peak_txt} "
        f"from sigma(0) = {_f(res['sigma0'])}; w_hat overshoot for a step in w {_f(100 * res['step_overshoot'])} % "
        f"(linearised loop {_f(100 * res['step_overshoot_closed_loop'])} %); at Ts the Euler-stepped estimator departs "
        f"from the continuous one by at most {_f(100 * eu)} % up to the bandwidth (ZOH {_f(100 * zo)} %, Tustin "
        f"{_f(100 * tu)} %). The linear figures assume the loop slides, (10); (est) has the measured ones"
    )
    data = {k: core.jsonable(res[k]) for k in ("bandwidth_rad_s", "estimation_error_gain", "un_transient_peak",
                                               "step_overshoot", "euler_max_Ts_estimator")}  # fmt: skip
    if eu > EULER_DEPARTURE_WARN:
        return CheckResult("fr", "estimator frequency response", "warning", data=data, status="violated",
                           message=msg + f" -- Euler departs by more than {EULER_DEPARTURE_WARN:.0%}: the generated "
                           "estimator is not the continuous design")  # fmt: skip
    return CheckResult("fr", "estimator frequency response", "pass", msg, data, status="proven")


def _linear_margins_text(res):
    m = res["margins"]

    def one(key, label):
        x = m[key]
        gm = x["gain_margin"]
        # the nearest destabilising gain may lie below 1 (a conditionally stable loop): say which side
        side = "a gain reduction" if gm is not None and math.isfinite(gm) and gm < 1 else "a gain increase"
        return (f"{label}: PM {_f(x['phase_margin_deg'])} deg at {_f(x['crossover_rad_s'])} rad/s, GM {_f(gm)} "
                f"({side}, {_f(x['gain_margin_db'])} dB away), delay margin {_f(x['delay_margin_s'])} s")  # fmt: skip

    return "; ".join([one("continuous", "continuous"), one("sampled", "sampled at Ts"),
                      one("sampled_delay", "with one-sample delay")])  # fmt: skip


def stability_margins(model, res, battery, points=None) -> CheckResult:
    """(m): p = q: the linear loop's margins, proven; otherwise robustness measured at points
    (``points``: :func:`~designer.measured.robustness.measured_robustness`'s, when measured already)."""
    title = "stability margins"
    req = model.spec.requirements
    if battery is not None:
        if points is None:
            points = measured_robustness(battery, *margin_points(battery, req))
        pts_txt = _points_text(points)
    data = _margins_data(res, points)
    if res is not None and res["linearisation"]["exact"]:
        ok_sampled, ok_delay = _sampled_stable(res)
        txt = "p = q, the loop itself (unsaturated): " + _linear_margins_text(res)
        if points is not None:
            txt += "; " + pts_txt
        return _proven_margins(title, ok_sampled, ok_delay, points, txt, data)
    lin = _frozen_margins_text(res)
    if points is None:
        return CheckResult("m", title, "warning", "UNPROVEN: the measured battery did not run" + lin, data,
                           status="unproven")  # fmt: skip
    head = ", ".join(f"{k} {'holds' if v else 'FAILS'}" for k, v in points.items())
    if all(points.values()):
        return CheckResult("m", title, "pass", pts_txt + lin, data, status="measured", headline=head)
    relax = ("" if req.min_gain_margin_db is not None or req.min_delay_margin_s is not None else
             " (the default points: [requirements] min_gain_margin_db and min_delay_margin_s relax them, 0 drops one)")
    return CheckResult("m", title, "error", "MARGIN: " + pts_txt + " -- the loop does not hold at every point" + relax
                       + lin, data, status="violated", headline="MARGIN: " + head)  # fmt: skip


def _points_text(points: dict) -> str:
    """The measured robustness points in words: each holds or fails."""
    return "measured (the generated step, battery (a) with the actuator limits): " + ", ".join(
        f"{k}: {'holds' if v else 'FAILS'}" for k, v in points.items())


def _margins_data(res, points) -> dict:
    """(m)'s data: the measured points, and the linear loop's figures where the analysis has them."""
    data = {"measured_points": points}
    if res is not None:
        data.update({k: core.jsonable(res[k]) for k in ("gain_margin", "phase_margin_deg", "delay_margin_s",
                                                        "closed_loop_stable", "euler_max_Ts_loop",
                                                        "sampled_max_Ts_loop", "sampled_max_Ts_loop_delay")})  # fmt: skip
    return data


def _sampled_stable(res) -> tuple[bool, bool]:
    """``(sampled, delayed)``: whether the exact linear loop is stable continuous, Euler-stepped and
    sampled, and whether it is with one sample of delay."""
    rad = res["spectral_radius"]
    ok_sampled = res["closed_loop_stable_continuous"] and rad["euler"] < 1 and rad["sampled"] < 1
    return ok_sampled, rad["sampled_delay"] < 1


def _proven_margins(title: str, ok_sampled, ok_delay, points, txt: str, data: dict) -> CheckResult:
    """(m) for p = q: the exact linear loop's stability decides, and the measured points must hold."""
    if not ok_sampled:
        return CheckResult("m", title, "error", "UNSTABLE: " + txt, data, status="violated")
    if points is not None and not all(points.values()):
        return CheckResult("m", title, "error", "MARGIN: the measured loop does not hold at every point: " + txt,
                           data, status="violated")  # fmt: skip
    if not ok_delay:
        return CheckResult("m", title, "warning", "UNSTABLE with a one-sample delay: " + txt, data, status="violated")
    return CheckResult("m", title, "pass", txt, data, status="proven")


def _frozen_margins_text(res) -> str:
    """The frozen linearisation's margins, for orientation ("" without the linear analysis)."""
    if res is None:
        return ""
    l_ = res["linearisation"]
    return (f"; for orientation only, the frozen linearisation at e2* = {_f(l_['e2'])} on sigma = 0 (not a proof): "
            + _linear_margins_text(res))  # fmt: skip


def describing_function_cycles(model, results, battery=None, hb=None) -> CheckResult:
    """(df): limit cycles predicted by describing functions, measured from the prediction
    (``hb``: :func:`~designer.analysis.describing.harmonic_balance`'s result, when computed)."""
    title = "limit cycles: describing function vs simulation"
    hb = hb or describing.harmonic_balance(model)
    if not hb["applicable"]:
        return CheckResult("df", title, "pass", hb["reason"] + "; (l) decides stability", status="not_applicable")
    cs = model.spec.check
    scale = max(max(abs(a), abs(b)) for a, b in cs.initial_errors)
    tol = cs.tolerance * scale  # below this (l.sim) calls a run converged
    # with a [differentiator] (l.sim) measures another loop: the estimated velocity and the ADC
    other_loop = battery is not None and battery.spec.differentiator is not None
    runs = _lsim_runs(results, other_loop)
    big, small, unstable = _split_cycles(hb["cycles"], tol)
    accept, _ = cycle_bound(model.spec)  # the same absolute bound (l.sim) judges a cycle by
    parts, sev, status = _predicted_cycles(model, big, accept, cs.duration)
    ends = [r["amplitude"] for r in runs if r["kind"] in ("converged", "decaying")]
    parts += [_negligible_cycle(c, tol, ends) for c in small]
    parts += [_threshold_cycle(c) for c in unstable]
    if other_loop:
        parts.append("the describing function is of the law with an exact velocity; (l.sim) measures the loop with "
                     "the differentiator and the sensing path, which the one-harmonic picture does not model")
    if not big:
        sev = _agreement(parts, sev, [r for r in runs if r["kind"] == "limit cycle"], other_loop)
    lo, hi = hb["amplitude_range"]
    msg = "; ".join(parts) + f" (harmonic balance over e2 amplitudes {_f(lo)}..{_f(hi)})"
    data = {"cycles": core.jsonable(hb["cycles"]), "tolerance": tol}
    return CheckResult("df", title, sev, msg, data, status=status)


def _lsim_runs(results, other_loop) -> list:
    """The runs of check (l.sim) among ``results`` (none when it measures ``other_loop``)."""
    lsim = next((r for r in results if r.id == "l.sim"), None)
    return [] if other_loop or not lsim else lsim.data.get("runs", [])


def _split_cycles(cycles, tol):
    """``(big, small, unstable)``: the stable cycles at or above the convergence tolerance
    ``tol`` and below it, and the unstable ones."""
    stable = [c for c in cycles if c["stable"]]
    return ([c for c in stable if c["e1_amplitude"] >= tol], [c for c in stable if c["e1_amplitude"] < tol],
            [c for c in cycles if not c["stable"]])  # fmt: skip


def _predicted_cycles(model, big, accept, duration):
    """``(parts, severity, status)`` of the significant stable cycles predicted, each simulated
    from the prediction: one that sustains is an error unless ``accept`` (max_limit_cycle_amplitude)
    allows its amplitude."""
    parts, sev, status = [], "pass", "measured"
    for c in big:
        cmp = describing.compare(model, {"cycles": [c]}, duration)[0]
        sm = cmp["simulated"]
        pred = f"predicted e1 amplitude {_f(c['e1_amplitude'])} at {_f(c['frequency_hz'])} Hz (e2 {_f(c['e2_amplitude'])})"
        if sm["kind"] != "limit cycle":
            parts.append(f"the prediction does not sustain: {pred}, but the loop started on it {sm['kind']}")
            continue
        accepted = accept is not None and sm["e1_amplitude"] <= accept
        if not accepted:
            sev, status = "error", "violated"
        parts.append(
            f"LIMIT CYCLE{' (within the cycle bound ' + _f(accept) + ')' if accepted else ''}: {pred}; simulated from "
            f"it: {_f(sm['e1_amplitude'])} at {_f(sm['frequency_hz'])} Hz (amplitude {cmp['amplitude_error']:+.1%}, "
            f"frequency {cmp['frequency_error']:+.1%})"
        )
    return parts, sev, status


def _negligible_cycle(c, tol, ends) -> str:
    """A stable cycle predicted below the convergence tolerance ``tol`` (``ends``: the final
    amplitudes of (l.sim)'s converging runs)."""
    seen = f"; (l.sim)'s runs end at |e1| {_f(min(ends))}..{_f(max(ends))}" if ends else ""
    return (f"a stable cycle of e1 amplitude {_f(c['e1_amplitude'])} at {_f(c['frequency_hz'])} Hz is predicted, below "
            f"the convergence tolerance {_f(tol)} of (l.sim): negligible{seen}")  # fmt: skip


def _threshold_cycle(c) -> str:
    """An unstable cycle predicted: the amplitude between decay and growth."""
    return (f"an unstable cycle at e1 amplitude {_f(c['e1_amplitude'])} ({_f(c['frequency_hz'])} Hz): a threshold "
            "between decaying and growing oscillations")  # fmt: skip


def _agreement(parts, sev, sim_cycles, other_loop) -> str:
    """With no significant cycle predicted: whether (l.sim)'s measured limit cycles ``sim_cycles``
    agree, added to ``parts``; the severity after it."""
    if sim_cycles:
        amps = ", ".join(f"{_f(r['amplitude'])} at {_f(r['frequency_hz'])} Hz" for r in sim_cycles)
        parts.append(f"DISAGREE: no significant cycle predicted, but (l.sim) measures limit cycles ({amps}): the "
                     "one-harmonic picture misses them")  # fmt: skip
        return "warning" if sev == "pass" else sev
    if not other_loop:
        parts.insert(0, "no limit cycle predicted above the convergence tolerance and none in (l.sim): they agree")
    return sev


LABELS = {
    "max_estimation_error_ratio": ("estimation error ratio |w~/w| (worst of |E|, the linearised loop, the measured "
                                   "sinusoids and the measured scenario)", "<="),
    "max_un_peak": ("u_n transient peak (worst of linear and measured)", "<="),
    "min_phase_margin_deg": ("phase margin of the linearised loop, sampled with one-sample delay, deg", ">="),
    "min_gain_margin_db": ("gain margin, dB (linear, and the measured loop at the required gain factors)", ">="),
    "min_delay_margin_s": ("delay margin, s (linear, and the measured loop at the required extra delay)", ">="),
    "max_step_overshoot": ("w_hat overshoot for a step in w (worst of Gf, the linearised loop and measured)", "<="),
    "max_limit_cycle_amplitude": ("largest sustained |e1| of the measured loop (l.sim)", "<="),
}


def requirement_checks(model, res, battery=None, measured=None, results=()) -> list:
    """One check per stated requirement, judged on the worst of the linear and measured figures
    (:func:`designer.analysis.core.requirement_figures`)."""
    out = []
    figures = requirement_figures(model, res, battery, measured, results)
    for name, limit in model.spec.requirements.stated().items():
        if name in ("max_velocity_error_ratio", "max_velocity_bias"):
            continue  # judged by (dif), on the differentiator's own measurement
        label, op = LABELS[name]
        fig = figures.get(name)
        cid, title = f"req.{name}", f"requirement {name}"
        if fig is None or fig["value"] is None:
            out.append(CheckResult(cid, title, "warning", status="unproven",
                                   message=f"UNPROVEN: {label}: nothing measures or proves it for this design"))
            continue
        v = fig["value"]
        ok = v <= limit if op == "<=" else v >= limit
        msg = f"{label} = {_f(v)}, required {op} {_f(limit)} ({fig['basis']})"
        data = core.jsonable({"name": name, "limit": limit, "value": v, "ok": bool(ok), **fig})
        if not ok:
            out.append(CheckResult(cid, title, "error", "VIOLATED: " + msg, data, status="violated"))
        elif fig["status"] == "unproven":
            out.append(CheckResult(cid, title, "warning", "UNPROVEN: " + msg, data, status="unproven"))
        else:
            out.append(CheckResult(cid, title, "pass", msg, data, status=fig["status"]))
    return out
