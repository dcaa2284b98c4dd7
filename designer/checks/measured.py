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
est        (b) the fundamental of w - w_hat and of e1 under w = A sin    a forced run diverges or
           wt, (c) a step in w, (d) the [simulation] scenario on the     faults; a law with an
           nominal plant, beside the linear figures                      estimate: a relative
                                                                         estimation error at or
                                                                         above
                                                                         :data:`EST_DEFAULT_LIMIT`
                                                                         (the estimator does worse
                                                                         than none, w_hat = 0), or
                                                                         above ``[requirements]
                                                                         max_estimation_error_ratio``
=========  ============================================================  =========================

Every figure of e1 is the plant's x - x_d; a run in which the controller faulted is an error
whatever the plant did.
"""

from __future__ import annotations

import math

from ..util.numbers import number
from .results import CheckResult

__all__ = ["LoopVerdict", "loop_verdict", "loop_check", "estimation_check", "combine_worlds", "EST_DEFAULT_LIMIT"]

#: (est)'s pass threshold on a relative estimation error (|w - w_hat|/A at a test frequency, max
#: |w - w_hat| / max |w| in the scenario) when [requirements] states none: at 1 the estimate is no
#: better than w_hat = 0
EST_DEFAULT_LIMIT = 1.0
#: severities from the best to the worst (the worst world decides a combined result)
_RANK = {"pass": 0, "warning": 1, "error": 2}


def _f(x):
    return number(x, missing="n/a")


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
        world = f"the generated step on {self.battery.world.description}, w = 0"
        if self.battery.spec.differentiator is not None:
            world += ", the differentiator on the measured position" + (" through the ADC" if self.battery.spec.io else "")
        txt = f"{world}; {cs.duration:g} s, tolerance {cs.tolerance:g}*|e(0)|: " + " | ".join(parts)
        if self.noise:
            amps = [r.amplitude for r in self.noise]
            txt += (f" | with the spec's sensor noise (not judged: no run converges below it) |e1| ends at "
                    f"{_f(min(amps))}..{_f(max(amps))}")  # fmt: skip
        if self.largest_sustained:
            ok = self.largest_sustained <= self.battery.cycle_accept
            txt += (f"; the largest sustained |e1| {_f(self.largest_sustained)} is {'within' if ok else 'above'} "
                    f"the cycle bound: {self.battery.cycle_basis}")  # fmt: skip
        return txt


def loop_verdict(battery, measured) -> LoopVerdict:
    """Battery (a) of ``measured`` summed up (:class:`LoopVerdict`)."""
    return LoopVerdict(battery, measured)


def loop_check(verdict: LoopVerdict) -> CheckResult:
    """(l.sim): battery (a)."""
    runs = verdict.runs
    b = verdict.battery
    data = {"runs": [r.as_dict() for r in runs], "holds": verdict.holds,
            "largest_sustained_amplitude": verdict.largest_sustained, "cycle_bound": b.cycle_accept,
            "cycle_bound_basis": b.cycle_basis}  # fmt: skip
    if not verdict.holds:
        kinds = sorted({r.kind for r in runs if b.verdict(r) == "fails"})
        failing = [r for r in runs if b.verdict(r) == "fails"]
        worst_amp = max(r.amplitude for r in failing)
        head = (f"{' / '.join(kinds).upper()}: amplitude {_f(worst_amp)}, {len(failing)}/{len(runs)} runs"
                if math.isfinite(worst_amp) else f"{' / '.join(kinds).upper()}: {len(failing)}/{len(runs)} runs")
        return CheckResult("l.sim", "closed loop, measured", "error", f"{' / '.join(kinds).upper()}: " + verdict.text(),
                           data, status="violated", headline=head)  # fmt: skip
    if any(b.verdict(r) == "chatters" for r in runs):
        return CheckResult("l.sim", "closed loop, measured", "warning",
                           "CHATTERING above the tolerance and the cycle bound (a switching law at fixed Ts cannot "
                           "settle below its sampled band; max_limit_cycle_amplitude accepts it): " + verdict.text(),
                           data,
                           status="measured")  # fmt: skip
    head = f"{len(runs)} runs hold, cycles <= {_f(b.cycle_accept)}"
    return CheckResult("l.sim", "closed loop, measured", "pass", verdict.text(), data, status="measured",
                       headline=head)


def estimation_check(battery, measured, linear=None) -> CheckResult:
    """(est): batteries (b)-(d), beside the linear |E(jw)| where the analysis has it."""
    lin = {round(e["omega"], 12): e for e in (linear or {}).get("estimation_error_gain", [])}
    req = battery.spec.requirements.max_estimation_error_ratio
    limit = EST_DEFAULT_LIMIT if req is None else req
    parts, finite, faults, relative = _sinusoid_runs(measured["sinusoids"], battery.has_estimate, lin)
    st = measured["step"]
    faults += st.get("fault_samples", 0)
    finite = finite and st.get("finite", True)
    parts.append(_step_text(st, linear))
    sc = measured["scenario"]
    if sc is not None:
        finite = finite and sc["finite"]
        faults += sc.get("fault_samples", 0)
        parts.append(_scenario_text(sc, relative))
    msg = (f"measured on the generated step and {battery.world.description}, after the transient, fundamental "
           "over 3 periods: " + "; ".join(parts))  # fmt: skip
    worst = max(relative, key=lambda r: r[1], default=None)
    data = {"sinusoids": measured["sinusoids"], "step": st, "scenario": sc, "fault_samples": faults,
            "relative_error_limit": limit if battery.has_estimate else None,
            "worst_relative_error": worst[1] if worst else None}  # fmt: skip
    title = "disturbance response, measured"
    if not finite:
        return CheckResult("est", title, "error", "DIVERGES under a disturbance: " + msg, data, status="violated")
    if faults:
        return CheckResult("est", title, "error", f"FAULTS: the controller faulted on {faults} samples of the "
                           "disturbance runs (it computed no u there): " + msg, data, status="violated")  # fmt: skip
    return _graded_estimate(title, msg, data, worst, req, limit)


def _sinusoid_runs(sinusoids, has_estimate: bool, lin: dict):
    """``(parts, finite, faults, relative)`` of battery (b): each run in words (beside the linear
    |E| at its frequency, ``lin``), whether all stayed finite, their fault samples, and their
    relative estimation errors ``[(what, value)]`` when the law has an estimate."""
    parts, finite, faults, relative = [], True, 0, []
    for s in sinusoids:
        finite = finite and s["finite"]
        faults += s.get("fault_samples", 0)
        if has_estimate:
            relative.append((f"|w - w_hat|/A at {_f(s['omega'])} rad/s", s["measured_gain"]))
        w = s["omega"]
        txt = f"w = {_f(w)} rad/s, A = {_f(s['amplitude'])}: |e1|/A {_f(s['e1_gain'])}"
        if has_estimate:
            txt += f", |w - w_hat|/A {_f(s['measured_gain'])}"
            e = lin.get(round(w, 12))
            if e is not None:
                ratio = s["measured_gain"] / e["gain"] if e["gain"] > 0 else math.inf
                txt += f" (linear |E| {_f(e['gain'])}: measured x{_f(ratio)})"
        parts.append(txt)
    return parts, finite, faults, relative


def _step_text(st: dict, linear) -> str:
    """Battery (c), the step in w, in words (beside the linear Gf's overshoot)."""
    step = f"step of {_f(st['amplitude'])} in w: max |e1| {_f(st['max_abs_e1'])}"
    if "w_hat_overshoot" in st:
        step += f", w_hat overshoot {_f(100 * st['w_hat_overshoot'])} %"
        if linear:
            step += f" (linear Gf {_f(100 * linear['step_overshoot'])} %)"
    if "un_peak" in st:
        step += f", peak |u_n| {_f(st['un_peak'])}"
    return step


def _scenario_text(sc: dict, relative: list) -> str:
    """Battery (d), the scenario, in words; its relative estimation error is appended to ``relative``."""
    txt = f"the [simulation] scenario on this world, second half: max |e1| {_f(sc['max_abs_e1'])}"
    if sc.get("estimation_error_scenario") is not None:
        txt += f", max |w - w_hat| / max |w| = {_f(sc['estimation_error_scenario'])}"
        relative.append(("max |w - w_hat| / max |w| in the scenario", sc["estimation_error_scenario"]))
    return txt


def _graded_estimate(title: str, msg: str, data: dict, worst, req, limit) -> CheckResult:
    """(est) of bounded, fault-free runs: the worst relative estimation error against ``limit``
    (``req``: the stated one, None for the default)."""
    if worst is None:
        return CheckResult("est", title, "pass", msg + "; pass: every run bounded, no fault (the law has no estimate "
                           "to grade)", data, status="measured")  # fmt: skip
    basis = ("[requirements] max_estimation_error_ratio" if req is not None
             else "the default: at 1 the estimate does no better than w_hat = 0")  # fmt: skip
    # the default bound is strict (an error equal to 1 is no estimate); a stated one is inclusive
    bad = not (worst[1] < limit if req is None else worst[1] <= limit)
    bound = f"{worst[0]} = {_f(worst[1])}, pass {'below' if req is None else 'at most'} {_f(limit)} ({basis})"
    head = f"|w-w^| ratio {_f(worst[1])} {'<' if req is None else '<='} {_f(limit)}"
    if bad:
        return CheckResult("est", title, "error", f"ESTIMATION ERROR: {bound}; " + msg, data, status="violated",
                           headline="ESTIMATION ERROR: " + head)  # fmt: skip
    return CheckResult("est", title, "pass", msg + f"; worst relative estimation error: {bound}", data,
                       status="measured", headline=head)  # fmt: skip


def combine_worlds(results) -> CheckResult:
    """One check's results on every declared world, ``[(world, CheckResult)]`` with the nominal world
    first, as one result: it passes only when every world's does; its severity and status are the
    worst world's (the first of the worst, so the nominal world where it ties), its message names
    that world, and its data are the nominal world's (what the other checks read) plus ``worlds``
    (each world's name, description, values, severity, status, message and data) and
    ``worst_world``."""
    (w0, r0), *_ = results
    worst_world, worst = max(results, key=lambda wr: _RANK[wr[1].severity])  # max keeps the first of equals
    if _RANK[worst.severity] == _RANK[r0.severity]:
        worst_world, worst = w0, r0
    per = [{**w.as_dict(), "severity": r.severity, "status": r.status, "message": r.message, "data": r.data}
           for w, r in results]  # fmt: skip
    data = {**r0.data, "worlds": per, "worst_world": worst_world.name}
    if len(results) == 1:
        return CheckResult(r0.id, r0.title, r0.severity, r0.message, data, status=r0.status, assumes=r0.assumes,
                           headline=r0.headline)  # fmt: skip
    names = [w.name for w, _ in results]
    failing = [w.name for w, r in results if r.severity != "pass"]
    if not failing:
        head = f"holds in all {len(names)} declared worlds ({', '.join(names)}); nominal: "
        brief = f"{len(names)}/{len(names)} worlds hold" + (f"; {r0.headline}" if r0.headline else "")
        return CheckResult(r0.id, r0.title, "pass", head + r0.message, data, status=r0.status, headline=brief)
    head = (f"{worst.severity.upper()} in {len(failing)} of the {len(names)} declared worlds ({', '.join(failing)}); "
            f"worst world '{worst_world.name}' ({worst_world.description}): ")  # fmt: skip
    # the deciding number first: a line cut at its width keeps it
    brief = f"{worst.headline or worst.message}; {len(failing)}/{len(names)} worlds ({worst_world.name})"
    return CheckResult(r0.id, r0.title, worst.severity, head + worst.message, data, status=worst.status,
                       headline=brief)
