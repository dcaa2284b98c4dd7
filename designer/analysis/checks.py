"""The frequency-response checks of ``designer check``, appended after (a)-(l.sim).

=============  =================================================================  ================
id             what it reports                                                    severity
=============  =================================================================  ================
fr             Gf bandwidth, estimation error at the disturbance frequencies      warning if Euler
               (paper's E and the closed loop), u_n transient, w_hat overshoot,   departs > 10 %
               Euler vs continuous estimator at Ts                                in the passband
m              margins of the linearised loop (continuous, sampled, sampled +     error: p = q and
               one-sample delay)                                                  unstable sampled;
                                                                                  warning otherwise
tk.T           claim: smaller T -> smaller estimation error, larger transient     warning if not at
tk.k           claim: larger k -> smaller transient (and its cost)                the design
tk.filter      claim: (24) has a smaller transient than (21) at equal error
df             describing-function limit cycles vs the simulated loop             warning: a cycle
                                                                                  exists, or they
                                                                                  disagree
req.<name>     each stated [requirements] threshold                               error if violated
=============  =================================================================  ================

The (T, k) grid here is coarse (:data:`~designer.analysis.core.CHECK_GRID_POINTS` per axis) to
keep ``designer check`` fast; ``designer analyze`` sweeps ``[analysis] grid_points``.
"""

from __future__ import annotations

import math

from ..checks import CheckResult
from . import core, describing, tk_map

EULER_DEPARTURE_WARN = 0.10


def _f(x):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "inf"
    return f"{x:.4g}"


def analysis_checks(model, results=()) -> list:
    """The checks of this module for ``model``; ``results`` are the checks run before (the
    describing-function check reads (l.sim) from them)."""
    if model.spec.law != "ntsm_ude":
        return []
    res = core.fast(model, full=False)
    out = [check_fr(model, res), check_margins(model, res)]
    freqs, _, sigma0 = core.analysis_settings(model)
    ev = tk_map.Evaluator(model, freqs, sigma0, loop=res.context["sloop"])
    grid = tk_map.sweep(ev, *tk_map.default_grid(model, core.CHECK_GRID_POINTS))
    for claim in (tk_map.claim_T(ev, grid), tk_map.claim_k(ev, grid), tk_map.claim_filter(model, ev)):
        out.append(claim_check(claim))
    out.append(check_df(model, results))
    out += requirement_checks(model, res)
    return out


def check_fr(model, res) -> CheckResult:
    """(fr): the estimator's frequency response at the spec's numbers."""
    est = res["estimation_error_gain"]
    errs = ", ".join(
        f"w = {_f(e['omega'])} rad/s: |E| = {_f(e['gain'])} (loop {_f(e['closed_loop_gain'])})" for e in est
    )
    d = res["discretisation"]["estimator"]
    eu, zo, tu = (d[f"{k}_departure_max"]["relative_error"] for k in ("euler", "zoh", "tustin"))
    sev = "warning" if eu > EULER_DEPARTURE_WARN else "pass"
    msg = (
        f"Gf bandwidth {_f(res['bandwidth_rad_s'])} rad/s; estimation error {errs}; u_n peak {_f(res['un_transient_peak'])} "
        f"from sigma(0) = {_f(res['sigma0'])}; w_hat overshoot for a step in w {_f(100 * res['step_overshoot'])} % "
        f"(closed loop {_f(100 * res['step_overshoot_closed_loop'])} %); at Ts the Euler-stepped estimator departs from "
        f"the continuous one by at most {_f(100 * eu)} % up to the bandwidth (ZOH {_f(100 * zo)} %, Tustin {_f(100 * tu)} %)"
    )
    if sev == "warning":
        msg += f" -- more than {EULER_DEPARTURE_WARN:.0%}: the generated estimator is not the continuous design"
    data = {k: core.jsonable(res[k]) for k in ("bandwidth_rad_s", "estimation_error_gain", "un_transient_peak",
                                               "step_overshoot", "euler_max_Ts_estimator")}  # fmt: skip
    return CheckResult("fr", "estimator frequency response", sev, msg, data)


def check_margins(model, res) -> CheckResult:
    """(m): stability margins of the linearised loop, with the one-sample delay at Ts."""
    lin = res["linearisation"]
    m = res["margins"]

    def one(key, label):
        x = m[key]
        gm = x["gain_margin"]
        # the nearest destabilising gain may lie below 1 (a conditionally stable loop): say which side
        side = "a gain reduction" if gm is not None and math.isfinite(gm) and gm < 1 else "a gain increase"
        return (f"{label}: PM {_f(x['phase_margin_deg'])} deg at {_f(x['crossover_rad_s'])} rad/s, GM {_f(gm)} "
                f"({side}, {_f(x['gain_margin_db'])} dB away), delay margin {_f(x['delay_margin_s'])} s")  # fmt: skip

    rad = res["spectral_radius"]
    txt = "; ".join([one("continuous", "continuous"), one("sampled", "sampled at Ts"),
                     one("sampled_delay", "with one-sample delay")])  # fmt: skip
    stable_ct = res["closed_loop_stable_continuous"]
    ok_sampled = stable_ct and rad["euler"] < 1 and rad["sampled"] < 1
    ok_delay = rad["sampled_delay"] < 1
    where = ""
    if lin["exact"]:
        head = "p = q, the loop itself"
        if not ok_sampled:
            sev = "error"
        elif not ok_delay:
            sev = "warning"
        else:
            sev = "pass"
    else:
        head = f"p != q, frozen at e2* = {_f(lin['e2'])} on sigma = 0 (not a proof)"
        sev = "pass" if (ok_sampled and ok_delay) else "warning"
        bad = [p["e2"] for p in lin["frozen_sweep"] if not p["stable"]]
        if bad:
            where = (f"; along the sliding motion the frozen loop is unstable for e2* in [{_f(min(bad))}, {_f(max(bad))}] -- a "
                     "frozen linearisation off an equilibrium proves nothing either way, see (df) and (l.sim)")  # fmt: skip
    verdict = "" if sev == "pass" else ("UNSTABLE: " if not ok_sampled else "UNSTABLE with a one-sample delay: ")
    msg = f"{verdict}{head}: {txt}{where}"
    data = {k: core.jsonable(res[k]) for k in ("gain_margin", "phase_margin_deg", "delay_margin_s", "closed_loop_stable",
                                               "euler_max_Ts_loop", "sampled_max_Ts_loop", "sampled_max_Ts_loop_delay")}  # fmt: skip
    return CheckResult("m", "margins of the linearised loop", sev, msg, data)


TITLES = {
    "T": "claim: smaller T, smaller error, larger transient",
    "k": "claim: larger k, smaller transient",
    "filter": "claim: (24) beats (21) at equal error",
}


def claim_check(claim) -> CheckResult:
    cid = f"tk.{claim['id']}"
    if not claim.get("applicable", True) or claim["holds_at_design"] is None:
        return CheckResult(cid, TITLES[claim["id"]], "pass", "not applicable: " + claim["message"])
    sev = "pass" if claim["holds_at_design"] else "warning"
    data = {k: claim[k] for k in ("holds_at_design", "grid_counts", "cost") if k in claim}
    return CheckResult(cid, TITLES[claim["id"]], sev, claim["message"], core.jsonable(data))


def check_df(model, results) -> CheckResult:
    """(df): limit cycles predicted by describing functions, against the simulated loop."""
    title = "limit cycles: describing function vs simulation"
    hb = describing.harmonic_balance(model)
    if not hb["applicable"]:
        return CheckResult("df", title, "pass", hb["reason"] + "; (l) decides stability")
    cs = model.spec.check
    scale = max(max(abs(a), abs(b)) for a, b in cs.initial_errors)
    tol = cs.tolerance * scale  # below this (l.sim) calls a run converged
    lsim = next((r for r in results if r.id == "l.sim"), None)
    sim_cycles = [r for r in (lsim.data["runs"] if lsim else []) if r["kind"] == "limit cycle"]
    stable = [c for c in hb["cycles"] if c["stable"]]
    unstable = [c for c in hb["cycles"] if not c["stable"]]
    big = [c for c in stable if c["e1_amplitude"] >= tol]
    small = [c for c in stable if c["e1_amplitude"] < tol]
    parts = []
    sev = "pass"
    for c in big:
        cmp = describing.compare(model, {"cycles": [c]}, cs.duration)[0]
        sm = cmp["simulated"]
        pred = f"predicted e1 amplitude {_f(c['e1_amplitude'])} at {_f(c['frequency_hz'])} Hz (e2 {_f(c['e2_amplitude'])})"
        if sm["kind"] == "limit cycle":
            sev = "warning"
            parts.append(
                f"LIMIT CYCLE: {pred}; simulated from it: {_f(sm['e1_amplitude'])} at {_f(sm['frequency_hz'])} Hz "
                f"(amplitude {cmp['amplitude_error']:+.1%}, frequency {cmp['frequency_error']:+.1%})"
            )
        else:
            sev = "warning"
            parts.append(f"DISAGREE: {pred}, but the simulation started on it {sm['kind']}")
    ends = [r["amplitude"] for r in (lsim.data["runs"] if lsim else []) if r["kind"] in ("converged", "decaying")]
    for c in small:
        seen = f"; (l.sim)'s runs end at |e1| {_f(min(ends))}..{_f(max(ends))}" if ends else ""
        parts.append(
            f"a stable cycle of e1 amplitude {_f(c['e1_amplitude'])} at {_f(c['frequency_hz'])} Hz is predicted, below "
            f"the convergence tolerance {_f(tol)} of (l.sim): negligible{seen}"
        )
    for c in unstable:
        parts.append(
            f"an unstable cycle at e1 amplitude {_f(c['e1_amplitude'])} ({_f(c['frequency_hz'])} Hz): a threshold "
            "between decaying and growing oscillations"
        )
    if not big:
        if sim_cycles:
            sev = "warning"
            amps = ", ".join(f"{_f(r['amplitude'])} at {_f(r['frequency_hz'])} Hz" for r in sim_cycles)
            parts.append(f"DISAGREE: no significant cycle predicted, but (l.sim) finds limit cycles ({amps})")
        else:
            parts.insert(0, "no limit cycle predicted above the convergence tolerance and none in (l.sim): they agree")
    lo, hi = hb["amplitude_range"]
    msg = "; ".join(parts) + f" (harmonic balance over e2 amplitudes {_f(lo)}..{_f(hi)})"
    data = {"cycles": core.jsonable(hb["cycles"]), "tolerance": tol}
    return CheckResult("df", title, sev, msg, data)


LABELS = {
    "max_estimation_error_ratio": ("estimation error ratio |w~/w| at the disturbance frequencies (worst of E and loop)", "<="),
    "max_un_peak": ("u_n transient peak", "<="),
    "min_phase_margin_deg": ("phase margin, sampled with one-sample delay, deg", ">="),
    "min_gain_margin_db": ("gain margin, sampled with one-sample delay, dB", ">="),
    "min_delay_margin_s": ("delay margin, s", ">="),
    "max_step_overshoot": ("w_hat overshoot for a step in w", "<="),
}


def requirement_checks(model, res) -> list:
    out = []
    for r in core.requirements(model, res):
        label, op = LABELS[r["name"]]
        v = r["value"]
        unstable = not res["closed_loop_stable"] and r["name"].startswith("min_")
        shown = "none (the linearised loop is unstable)" if unstable else _f(v)
        msg = f"{label} = {shown}, required {op} {_f(r['limit'])}"
        out.append(CheckResult(f"req.{r['name']}", f"requirement {r['name']}", "pass" if r["ok"] else "error",
                               msg if r["ok"] else "VIOLATED: " + msg, core.jsonable(r)))  # fmt: skip
    return out
