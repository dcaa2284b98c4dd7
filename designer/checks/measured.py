"""Checks measured on the nonlinear sampled loop: the battery of :mod:`designer.measured.battery`.

=========  ============================================================  =========================
id         what is measured                                              error when
=========  ============================================================  =========================
l.sim      (a): regulation from every ``[check]`` initial error, w = 0,  a run diverges, grows, or
           without and with the actuator limits                          sustains an error above
                                                                         tolerance (a limit cycle,
                                                                         a stall) that
                                                                         ``[requirements]
                                                                         max_limit_cycle_amplitude``
                                                                         does not accept
est        (b) the fundamental of w - w_hat and of e1 under w = A sin    a forced run diverges
           wt, (c) a step in w, (d) the [simulation] scenario on the
           nominal plant, beside the linear figures
=========  ============================================================  =========================
"""

from __future__ import annotations

import math

from .results import CheckResult

__all__ = ["LoopVerdict", "loop_verdict", "loop_check", "estimation_check"]

def _f(x):
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return f"{x:.4g}"


class LoopVerdict:
    """Battery (a) summed up: does the loop hold, and the words that say so."""

    def __init__(self, battery, measured):
        self.battery = battery
        groups = [("", measured["initial_errors"])]
        if measured.get("initial_errors_limited"):
            groups.append(("with the actuator limits", measured["initial_errors_limited"]))
        self.groups = groups
        self.runs = [r for _, runs in groups for r in runs]
        self.holds = battery.holds(self.runs)
        self.noise = measured.get("initial_errors_noise")
        sustained = [r.amplitude for r in self.runs if r.kind in ("limit cycle", "chattering", "stalled")]
        self.largest_sustained = max(sustained, default=0.0)

    def text(self) -> str:
        """The runs in words: the world, the tolerance, each run's verdict, the noise floor."""
        cs = self.battery.spec.check
        parts = []
        for label, runs in self.groups:
            head = f"{label}: " if label else ""
            parts.append(head + "; ".join(f"{r.label}: {r.describe()}" for r in runs))
        world = "the generated step on the nominal plant, forward Euler at Ts, w = 0"
        if self.battery.spec.differentiator is not None:
            world += ", the differentiator on the measured position" + (" through the ADC" if self.battery.spec.io else "")
        txt = f"{world}; {cs.duration:g} s, tolerance {cs.tolerance:g}*|e(0)|: " + " | ".join(parts)
        if self.noise:
            amps = [r.amplitude for r in self.noise]
            txt += (f" | with the spec's sensor noise (not judged: no run converges below it) |e1| ends at "
                    f"{_f(min(amps))}..{_f(max(amps))}")  # fmt: skip
        accept = self.battery.cycle_accept
        if accept is not None and self.largest_sustained:
            ok = self.largest_sustained <= accept
            txt += (f"; the largest sustained |e1| {_f(self.largest_sustained)} is {'within' if ok else 'above'} "
                    f"[requirements] max_limit_cycle_amplitude = {_f(accept)}")  # fmt: skip
        return txt


def loop_verdict(battery, measured) -> LoopVerdict:
    """Battery (a) of ``measured`` summed up (:class:`LoopVerdict`)."""
    return LoopVerdict(battery, measured)


def loop_check(verdict: LoopVerdict) -> CheckResult:
    """(l.sim): battery (a)."""
    runs = verdict.runs
    b = verdict.battery
    data = {"runs": [r.as_dict() for r in runs], "holds": verdict.holds,
            "largest_sustained_amplitude": verdict.largest_sustained}  # fmt: skip
    if not verdict.holds:
        kinds = sorted({r.kind for r in runs if b.verdict(r) == "fails"})
        return CheckResult("l.sim", "closed loop, measured", "error", f"{' / '.join(kinds).upper()}: " + verdict.text(),
                           data, status="violated")  # fmt: skip
    if any(b.verdict(r) == "chatters" for r in runs):
        return CheckResult("l.sim", "closed loop, measured", "warning",
                           "CHATTERING above the tolerance (a switching law at fixed Ts cannot settle below its "
                           "sampled band; max_limit_cycle_amplitude accepts it): " + verdict.text(), data,
                           status="measured")  # fmt: skip
    return CheckResult("l.sim", "closed loop, measured", "pass", verdict.text(), data, status="measured")


def estimation_check(battery, measured, linear=None) -> CheckResult:
    """(est): batteries (b)-(d), beside the linear |E(jw)| where the analysis has it."""
    parts = []
    lin = {round(e["omega"], 12): e for e in (linear or {}).get("estimation_error_gain", [])}
    finite = True
    for s in measured["sinusoids"]:
        finite = finite and s["finite"]
        w = s["omega"]
        txt = f"w = {_f(w)} rad/s, A = {_f(s['amplitude'])}: |e1|/A {_f(s['e1_gain'])}"
        if battery.has_estimate:
            txt += f", |w - w_hat|/A {_f(s['measured_gain'])}"
            e = lin.get(round(w, 12))
            if e is not None:
                ratio = s["measured_gain"] / e["gain"] if e["gain"] > 0 else math.inf
                txt += f" (linear |E| {_f(e['gain'])}: measured x{_f(ratio)})"
        parts.append(txt)
    st = measured["step"]
    step = f"step of {_f(st['amplitude'])} in w: max |e1| {_f(st['max_abs_e1'])}"
    if "w_hat_overshoot" in st:
        step += f", w_hat overshoot {_f(100 * st['w_hat_overshoot'])} %"
        if linear:
            step += f" (linear Gf {_f(100 * linear['step_overshoot'])} %)"
    if "un_peak" in st:
        step += f", peak |u_n| {_f(st['un_peak'])}"
    parts.append(step)
    sc = measured["scenario"]
    if sc is not None:
        finite = finite and sc["finite"]
        txt = f"the [simulation] scenario on the nominal plant, second half: max |e1| {_f(sc['max_abs_e1'])}"
        if sc.get("estimation_error_scenario") is not None:
            txt += f", max |w - w_hat| / max |w| = {_f(sc['estimation_error_scenario'])}"
        parts.append(txt)
    msg = ("measured on the generated step and the nominal plant, after the transient, fundamental over 3 periods: "
           + "; ".join(parts))  # fmt: skip
    data = {"sinusoids": measured["sinusoids"], "step": st, "scenario": sc}
    if not finite:
        return CheckResult("est", "disturbance response, measured", "error", "DIVERGES under a disturbance: " + msg,
                           data, status="violated")  # fmt: skip
    return CheckResult("est", "disturbance response, measured", "pass", msg, data, status="measured")
