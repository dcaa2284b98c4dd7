"""``designer claims``: the paper's claims, judged on the spec's own design and scenario.

Each claim gets a verdict -- ``verified``, ``refuted``, ``not_checkable``, ``conditional`` (it
follows from a proof that assumes what the design does not guarantee, a check's ``assumes``) or
``inconclusive`` (the two sides differ by less than the measurement's resolution, which the
evidence states) -- and the numbers behind it.  Proofs come from ``designer check`` (on the
spec's objects), measurements from the measured battery (the generated step on the nominal plant), and the comparison claims from the
very metrics ``designer simulate --compare all`` prints for the same spec (the same function
computes them), so a verdict never disagrees with a number the tool shows elsewhere.

==================  ========================================================================
id                  the paper's claim
==================  ========================================================================
reaching            (9), (16), (17): with (7)-(8) and w_hat = w, sigma sigma' < 0 for e2 != 0
stability           the closed loop with the estimator (13) is stable: sliding is reached
                    from anywhere and the errors converge
eq22                the estimation error is (22) / (25): w~ = (1 - Gf) w -- in the measured loop,
                    |w - w_hat|/A at each [analysis] frequency within 25 % of |E(jw)|
l2_best             the proposed law has the smallest l2(e1) of the six (Fig. 10)
low_amplitude_u     its control has the lowest amplitude: the smallest max|u| of the six
smooth_u            its control is continuous, the smoothest: the smallest TV(u) of the six
T_tradeoff          a smaller T gives a smaller estimation error and a larger u_n transient
k_tradeoff          a larger k gives a smaller u_n transient
filter24_vs_21      (24) has a smaller u_n transient than (21) at equal estimation error
estimator_off_error switching the estimator off leaves a steady error (Section VI)
==================  ========================================================================
"""

from __future__ import annotations

import dataclasses
import math
import tempfile

import control as ct
import numpy as np
from scipy.optimize import brentq

from ..analysis.core import applies_to
from ..analysis.margins import freqresp
from ..analysis.requirements import sigma0_for
from ..analysis.transfer import error_tf
from ..checks import run_checks
from ..engine import PLANT_ERROR, Loop
from ..laws import LAWS, VARIANTS
from ..measured import Battery, worker_pool
from ..model import build_model, law_model
from ..sim import simulate
from ..spec import Spec
from ..util.numbers import number

__all__ = ["claims", "claims_without_comparison", "format_claims", "CLAIM_IDS", "EQ22_TOLERANCE", "VERDICTS"]

CLAIM_IDS = ("reaching", "stability", "eq22", "l2_best", "low_amplitude_u", "smooth_u", "T_tradeoff", "k_tradeoff",
             "filter24_vs_21", "estimator_off_error")  # fmt: skip
EQ22_TOLERANCE = 0.25
#: every verdict a claim may get
VERDICTS = ("verified", "refuted", "not_checkable", "conditional", "inconclusive")
LOCAL = 1.25  # the trade-off claims compare x/1.25, x, 1.25 x
#: the laws of the comparison, in the registry's order: one per law of its variants (the paper's six)
COMPARED = tuple(dict.fromkeys(v.law for v in VARIANTS))
TEXT = {
    "reaching": "(9), (16), (17): with u_eq of (8) and w_hat = w (12), sigma sigma' < 0 for e2 != 0: the reaching "
    "condition holds",
    "stability": "closed-loop stability: with the estimator (13) in the loop, sliding mode is reached from anywhere "
    "and the tracking errors converge",
    "eq22": "the estimation error is w~ = (1 - Gf(s)) w, (22) for (21) and (25) for (24): |w~/w| = |E(jw)|",
    "l2_best": "the proposed control structure renders the best l2(e1) index of the compared controllers (Fig. 10)",
    "low_amplitude_u": "the control signal of the proposed structure is continuous and of low amplitude (Fig. 6): "
    "the smallest max|u| of the compared controllers",
    "smooth_u": "the proposed control is continuous, avoiding the chattering of discontinuous laws: the smallest "
    "total variation of u of the compared controllers",
    "T_tradeoff": "a smaller T implies a smaller estimation error but a larger magnitude of the transient of u_n",
    "k_tradeoff": "the magnitude of the transient of u_n can be reduced by increasing the value of k",
    "filter24_vs_21": "filter (24) estimates with a smaller transient of u_n than filter (21)",
    "estimator_off_error": "when the estimator is turned off the position error grows to a steady error "
    "(Figs. 12-13: about -0.0065 m on the rig)",
}


def _claim(cid, verdict, evidence):
    return {"id": cid, "text": TEXT[cid], "verdict": verdict, "evidence": evidence}


def _f(x):
    return number(x, missing="n/a")


def _is_paper_law(spec: Spec) -> bool:
    return applies_to(spec)


def _filter(spec: Spec):
    """The spec's estimator filter at its numbers (:meth:`designer.laws.Law.estimator_filter`; None
    for a law without one): its order, T and k and the run-time parameters that set them."""
    return LAWS[spec.law].estimator_filter(spec.gains)


def claims(spec: Spec, checks=None, sim=None, battery=None, measured=None, tuned=None) -> dict:
    """Every claim of :data:`CLAIM_IDS` on ``spec``; the check results, the
    ``simulate --compare all`` document and the battery are computed when not given, and so are
    the claims that need no comparison (``measured``: :func:`claims_without_comparison`'s, when
    the caller has run it beside the simulation).  ``tuned`` (:class:`designer.sim.tuned.Tuned`):
    the comparison claims are judged with every law at its tuned gains (``designer tune``'s
    protocol: the same budget, objective and constraints for every law)."""
    if measured is None:
        measured = claims_without_comparison(spec, checks, battery)
    if sim is None and spec.simulation is not None:
        sim = comparison(spec, tuned)
    by_id = {c["id"]: c for c in (*measured, *comparison_claims(spec, sim))}
    return {"name": spec.name, "claims": [by_id[c] for c in CLAIM_IDS]}


def claims_without_comparison(spec: Spec, checks=None, battery=None) -> list[dict]:
    """The claims judged by the proofs and the measured battery alone -- every one but the
    comparison of the six laws -- so that they can be measured while ``simulate`` runs."""
    model = build_model(spec)
    if checks is None:
        checks = run_checks(model)
    by_id = {r.id: r for r in checks}
    if battery is None:
        battery = Battery(spec, model)
    return [
        reaching(spec, by_id),
        stability(spec, by_id),
        eq22(spec, battery, by_id.get("est")),
        T_tradeoff(spec, battery),
        k_tradeoff(spec, battery),
        filter24_vs_21(spec, battery),
        estimator_off_error(spec, battery),
    ]


def comparison(spec, tuned=None):
    """``designer simulate --compare all``'s metrics for ``spec`` (no figures, no files kept), with
    ``tuned`` at every law's tuned gains."""
    with tempfile.TemporaryDirectory(prefix="designer-claims-") as work:
        return simulate(spec, compare_all=True, out_dir=work, python_check=False, reference=False, progress=False,
                        figures_on=False, checks=False, tuned=tuned)  # fmt: skip


# --------------------------------------------------------------------------- proofs
def reaching(spec, by_id):
    if not _is_paper_law(spec):
        return _claim("reaching", "not_checkable", "the claim is about the proposed law (ntsm_ude, estimator 'paper'); "
                      f"this spec's law is {spec.law}")  # fmt: skip
    parts = [by_id[c] for c in ("b", "c", "d") if c in by_id]
    ok = len(parts) == 3 and all(r.status == "proven" for r in parts)
    assumed = list(dict.fromkeys(a for r in parts for a in r.assumes))
    evidence = "; ".join(f"({r.id}) {r.status}: {r.message}" for r in parts)
    if assumed:
        evidence += (f". Conditional: the proof assumes {', '.join(assumed)}, which the estimator (11) does not give "
                     "(see 'stability' for the measured loop)")  # fmt: skip
    verdict = ("conditional" if assumed else "verified") if ok else "refuted"
    return _claim("reaching", verdict, evidence)


def stability(spec, by_id):
    r, sim = by_id.get("l"), by_id.get("l.sim")
    if sim is None:
        return _claim("stability", "not_checkable", "no measured loop")
    verdict = "verified" if sim.severity != "error" and (r is None or r.severity != "error") else "refuted"
    if sim.status == "unproven":
        verdict = "not_checkable"
    ev = f"(l.sim) {sim.status}: {sim.message}"
    if r is not None:
        ev = f"(l) {r.status}: {r.message}; " + ev
    return _claim("stability", verdict, ev)


# --------------------------------------------------------------------------- measured
def eq22(spec, battery, est=None):
    """(22)/(25) against battery (b): from check (est)'s runs when given, else run here."""
    if not _is_paper_law(spec) and not (spec.law == "ntsm_ude"):
        return _claim("eq22", "not_checkable", f"(22)/(25) are the proposed law's; this spec's law is {spec.law}")
    m = law_model(spec)
    freqs, amps = spec.analysis.test_signals()
    E = abs(freqresp(ct.ss(error_tf(m)), freqs))
    done = {(s["omega"], s["amplitude"]): s for s in (est.data or {}).get("sinusoids", [])} if est is not None else {}
    parts, ok = [], True
    for w, a, e in zip(freqs, amps, E):
        s = done.get((w, a)) or battery.sinusoid(w, a)
        meas = s.get("measured_gain", math.inf)
        ratio = meas / e if e > 0 else math.inf
        good = abs(ratio - 1.0) <= EQ22_TOLERANCE
        ok = ok and good
        parts.append(f"w = {_f(w)} rad/s: |E(jw)| = {_f(float(e))}, measured |w - w_hat|/A = {_f(meas)} "
                     f"(x{_f(ratio)}{'' if good else ', outside +-25 %'})")  # fmt: skip
    eq = "(22)" if _filter(spec).order == 1 else "(25)"
    return _claim("eq22", "verified" if ok else "refuted",
                  f"{eq} against battery (b) (the generated step on the nominal plant, regulation under A sin(wt)): "
                  + "; ".join(parts))  # fmt: skip


def comparison_claims(spec, sim):
    ids = ("l2_best", "low_amplitude_u", "smooth_u")
    if sim is None:
        return [_claim(c, "not_checkable", "the spec has no [simulation] scenario to compare the laws on") for c in ids]
    laws = sim["laws"]
    six = [k for k in COMPARED if k in laws]
    if "ntsm_ude" not in laws or len(six) < len(COMPARED):
        return [_claim(c, "not_checkable", "the comparison lacks the proposed law or one of the others") for c in ids]
    out = []
    # the protocol the comparison was made under: tuned alike, or each law at the gains it was given
    if sim.get("tuned"):
        protocol = f"; protocol: {sim['tuned']['protocol']}"
    else:
        protocol = ("; protocol: the comparison laws at their [simulation.compare] or Section V gains, not tuned for "
                    "this plant (designer tune SPEC --law all, then claims --tuned DIR, compares them alike)")  # fmt: skip
    for cid, key, label in (("l2_best", "l2", "l2(e1)"), ("low_amplitude_u", "max_abs_u", "max|u|"),
                            ("smooth_u", "tv_u_per_s", "TV(u)/s")):  # fmt: skip
        vals = {k: laws[k][key] for k in six}
        best = min(vals, key=vals.get)
        ours = vals["ntsm_ude"]
        verdict = "verified" if best == "ntsm_ude" else "refuted"
        ranking = ", ".join(f"{k} {_f(v)}" for k, v in sorted(vals.items(), key=lambda kv: kv[1]))
        out.append(_claim(cid, verdict, f"{label} in the [simulation] scenario (the metrics of simulate --compare "
                                        f"all): proposed {_f(ours)}; ranking {ranking}{protocol}"))  # fmt: skip
    return out


def _trade(battery, params_list, sigma0):
    """Battery (a), (b) and the u_n transient at each of ``params_list``, every run in parallel."""
    freqs, amps = battery.spec.analysis.test_signals()
    with worker_pool() as pool:
        futs = [([pool.submit(j) for j in battery.initial_error_jobs(params=params)],
                 [pool.submit(battery.sinusoid, w, a, params) for w, a in zip(freqs, amps)],
                 pool.submit(battery.un_peak, sigma0, params)) for params in params_list]  # fmt: skip
        rows = []
        for params, (runs, sins, pk) in zip(params_list, futs):
            rows.append({"params": params, "holds": battery.holds([f.result() for f in runs]),
                         "error_measured": max(f.result().get("measured_gain", math.inf) for f in sins),
                         "un_peak_measured": pk.result()["peak"]})  # fmt: skip
    return rows


def _sigma0(spec):
    return sigma0_for(spec, law_model(spec))


def T_tradeoff(spec, battery):
    if not _is_paper_law(spec):
        return _claim("T_tradeoff", "not_checkable", "the claim is about the proposed law's filter T")
    filt = _filter(spec)
    T = filt.T
    rows = _trade(battery, [filt.params(T=T / LOCAL), filt.params(T=T), filt.params(T=T * LOCAL)], _sigma0(spec))
    e = [r["error_measured"] for r in rows]
    u = [r["un_peak_measured"] for r in rows]
    ok = all(r["holds"] for r in rows) and e[0] < e[1] < e[2] and u[0] > u[1] > u[2]
    why = "" if all(r["holds"] for r in rows) else " (the measured loop does not settle at every T)"
    return _claim("T_tradeoff", "verified" if ok else "refuted",
                  f"measured at T = {_f(T / LOCAL)} / {_f(T)} / {_f(T * LOCAL)}: estimation error {_f(e[0])} / "
                  f"{_f(e[1])} / {_f(e[2])}, u_n peak {_f(u[0])} / {_f(u[1])} / {_f(u[2])}{why}")  # fmt: skip


def k_tradeoff(spec, battery):
    if not _is_paper_law(spec) or _filter(spec).order != 2:
        return _claim("k_tradeoff", "not_checkable", "the claim is about the damping k of filter (24)")
    filt = _filter(spec)
    k = filt.k
    rows = _trade(battery, [filt.params(k=k / LOCAL), filt.params(k=k), filt.params(k=k * LOCAL)], _sigma0(spec))
    u = [r["un_peak_measured"] for r in rows]
    e = [r["error_measured"] for r in rows]
    ok = all(r["holds"] for r in rows) and u[0] > u[1] > u[2]
    why = "" if all(r["holds"] for r in rows) else " (the measured loop does not settle at every k)"
    return _claim("k_tradeoff", "verified" if ok else "refuted",
                  f"measured at k = {_f(k / LOCAL)} / {_f(k)} / {_f(k * LOCAL)}: u_n peak {_f(u[0])} / {_f(u[1])} / "
                  f"{_f(u[2])}; at the price of the estimation error {_f(e[0])} / {_f(e[1])} / {_f(e[2])}{why}")  # fmt: skip


def filter24_vs_21(spec, battery):
    """(24) at the spec's design against (21) with T retuned to the same measured error."""
    if not _is_paper_law(spec):
        return _claim("filter24_vs_21", "not_checkable", "the claim is about the proposed law's filters")
    freqs, amps = spec.analysis.test_signals()
    sigma0 = _sigma0(spec)
    g = _filter(spec)
    other = 1 if g.order == 2 else 2
    spec2 = dataclasses.replace(spec, gains=dict(spec.gains, order=other, k=None if other == 1 else 1.0))
    b2 = Battery(spec2)
    at = _filter(spec2).params  # the run-time parameters of the other filter at a T
    mine, theirs = (battery, b2)

    def err(b, params):
        with worker_pool() as pool:  # the frequencies' runs at once
            runs = list(pool.map(lambda wa: b.sinusoid(wa[0], wa[1], params), zip(freqs, amps)))
        return max(r.get("measured_gain", math.inf) for r in runs)

    target = err(mine, None)
    if not math.isfinite(target):
        return _claim("filter24_vs_21", "not_checkable", "the design's measured estimation error is not finite")
    lo, hi = math.log(g.T / 50.0), math.log(g.T * 50.0)
    f_lo, f_hi = err(theirs, at(T=math.exp(lo))) - target, err(theirs, at(T=math.exp(hi))) - target
    if not (f_lo < 0 < f_hi):
        return _claim("filter24_vs_21", "not_checkable",
                      f"no {'(21)' if other == 1 else '(24)'} filter with T in [T/50, 50 T] reaches the design's measured "
                      f"error {_f(target)}")  # fmt: skip
    # Brent's method in log T on the measured error (monotone in T over the bracket, and smooth:
    # about half the runs of a bisection to the same 1e-3 in log T)
    def gap(z):  # a run that does not stay finite counts as far above the target, as in a bisection
        d = err(theirs, at(T=math.exp(z))) - target
        return d if math.isfinite(d) else 1e300

    xtol = 1e-3
    z2 = brentq(gap, lo, hi, xtol=xtol, maxiter=30)
    T2 = math.exp(z2)
    (p_mine, hold_mine), (p_theirs, hold_theirs), resolution = _u_n_peaks(mine, theirs, sigma0, at, z2, T2, xtol)
    p24, p21 = (p_mine, p_theirs) if g.order == 2 else (p_theirs, p_mine)
    h24, h21 = (hold_mine, hold_theirs) if g.order == 2 else (hold_theirs, hold_mine)
    return _filter24_vs_21_claim(g, T2, target, sigma0, xtol, (p24, h24), (p21, h21), resolution)


def _u_n_peaks(mine, theirs, sigma0, at, z2, T2, xtol):
    """``((peak, holds) of the design, (peak, holds) of the other filter at T = e^z2, resolution)``:
    the u_n peaks from e(0) = (sigma0, 0), whether each measured loop settles, and the other filter's
    peak change over the root-finder's tolerance in log T."""
    T2 = math.exp(z2)
    with worker_pool() as pool:
        pk_mine, pk_theirs = pool.submit(mine.un_peak, sigma0), pool.submit(theirs.un_peak, sigma0, at(T=T2))
        # the retuned T is known to within the root-finder's tolerance in log T: its u_n peak at either
        # end of that interval is the resolution of the comparison
        pk_ends = [pool.submit(theirs.un_peak, sigma0, at(T=math.exp(z2 + d))) for d in (-xtol, xtol)]
        runs_mine = [pool.submit(j) for j in mine.initial_error_jobs()]
        runs_theirs = [pool.submit(j) for j in theirs.initial_error_jobs(params=at(T=T2))]
        p_mine, p_theirs = pk_mine.result()["peak"], pk_theirs.result()["peak"]
        resolution = max(abs(f.result()["peak"] - p_theirs) for f in pk_ends)
        hold_mine = mine.holds([f.result() for f in runs_mine])
        hold_theirs = theirs.holds([f.result() for f in runs_theirs])
    return (p_mine, hold_mine), (p_theirs, hold_theirs), resolution


def _filter24_vs_21_claim(g, T2, target, sigma0, xtol, at24, at21, resolution):
    """The claim's verdict and evidence from the u_n peak and settling ``(peak, holds)`` of (24) and
    (21) at the same measured error ``target`` (``g``: the design's filter, ``T2``: the other's T)."""
    (p24, h24), (p21, h21) = at24, at21
    ok = h24 and (p24 < p21 or not h21)
    close = h24 and h21 and abs(p24 - p21) <= resolution
    t24 = g.T if g.order == 2 else T2
    t21 = T2 if g.order == 2 else g.T
    verdict = "inconclusive" if close else ("verified" if ok else "refuted")
    return _claim("filter24_vs_21", verdict,
                  f"at the same measured estimation error {_f(target)}: (24) T = {_f(t24)}, k = "
                  f"{_f(g.k if g.order == 2 else 1.0)}: u_n peak {_f(p24)}{'' if h24 else ' (does not settle)'}; "
                  f"(21) T = {_f(t21)}: u_n peak {_f(p21)}{'' if h21 else ' (does not settle)'} (measured from "
                  f"e(0) = ({_f(sigma0)}, 0)); difference {_f(abs(p24 - p21))} against the resolution {_f(resolution)} "
                  f"(the retuned T's u_n peak over its root-finder tolerance, log T +-{xtol:g})"
                  + ("; inconclusive: the difference is within the resolution" if close else ""))  # fmt: skip


def estimator_off_error(spec, battery):
    """The [simulation] scenario as ``simulate`` runs it (the spec's true plant or rig model),
    with the estimator switched off at ``estimator_off_at`` (default: half way); e1 over the
    settled part of each phase.  Without a scenario: the nominal world under a constant
    disturbance of height A_1."""
    if _filter(spec) is None:
        return _claim("estimator_off_error", "not_checkable", f"the law {spec.law} has no estimator to switch off")
    sim = spec.simulation
    if sim is not None:
        loop = Loop(spec)
        world, where = {}, "the [simulation] scenario"
        duration = sim.duration
        off = sim.estimator_off_at if sim.estimator_off_at is not None else duration / 2.0
        settle = sim.settle_time
    else:
        loop = battery.loop
        _, amps = spec.analysis.test_signals()
        world = {"ref_scale": 0.0, "dist_scale": 0.0, "test_step": amps[0], "noise": 0.0}
        where = f"the nominal plant under a constant w = {_f(amps[0])}"
        duration = 2.0 * spec.check.duration
        off, settle = duration / 2.0, 10.0
    settle = min(settle, 0.5 * off, 0.5 * (duration - off))
    log = loop.run(loop.samples(duration), cols=("t", PLANT_ERROR), world=world, ude_off_at=off)
    t, e1 = log[:, 0], log[:, 1]
    on, no = (t >= settle) & (t < off), t >= off + settle
    if not (on.any() and no.any()):
        return _claim("estimator_off_error", "not_checkable", "the run is too short for two settled phases")
    r_on, r_off = float(np.sqrt(np.mean(e1[on] ** 2))), float(np.sqrt(np.mean(e1[no] ** 2)))
    m_on, m_off = float(np.mean(e1[on])), float(np.mean(e1[no]))
    ok = r_off >= 2.0 * r_on
    return _claim("estimator_off_error", "verified" if ok else "refuted",
                  f"{where}, estimator off at {_f(off)} s, {_f(settle)} s left out of each phase: e1 RMS {_f(r_on)} with "
                  f"the estimator, {_f(r_off)} without (x{_f(r_off / r_on if r_on > 0 else math.inf)}); mean "
                  f"{_f(m_on)} / {_f(m_off)} (the paper reports about -0.0065 m on its rig); verified when the RMS at "
                  "least doubles")  # fmt: skip


def format_claims(doc) -> str:
    """The claims as ``designer claims`` prints them: verdict, id, the paper's text, the evidence."""
    lines = [f"{doc['name']}: the paper's claims on this design"]
    width = max(len(c["id"]) for c in doc["claims"])
    for c in doc["claims"]:
        lines.append(f"  {c['verdict']:<13} {c['id']:<{width}}  {c['text']}")
        lines.append(f"  {'':<13} {'':<{width}}  evidence: {c['evidence']}")
    counts = {v: sum(c["verdict"] == v for c in doc["claims"]) for v in VERDICTS}
    lines.append(", ".join(f"{n} {v.replace('_', ' ')}" for v, n in counts.items() if n or v in VERDICTS[:3]))
    lines[-1] = "  " + lines[-1]
    return "\n".join(lines)
