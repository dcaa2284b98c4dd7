"""The figure each ``[requirements]`` threshold is judged on: the worst of the linear and the
measured ones, with what it rests on (``basis``) and how it was earned (``status``)."""

from __future__ import annotations

import math

from ..model import Model
from ..spec import Spec
from .transfer import sigma0_default

__all__ = ["requirement_figures", "requirements", "sigma0_for"]


def requirements(model: Model, res, measured=None) -> list:
    """``[{name, limit, value, ok, basis, status}]`` for every stated requirement, on the worst of
    the linear and the measured figures (the analysis' own measured margins and transient)."""
    figs = requirement_figures(model, res, None, measured, ())
    if res.get("un_transient_peak_measured") is not None:
        lin = res["un_transient_peak"]
        v = max(x for x in (lin, res["un_transient_peak_measured"]) if x is not None)
        figs["max_un_peak"] = {"value": v, "status": "measured",
                               "basis": f"linear {lin}, measured {res['un_transient_peak_measured']:.4g}"}  # fmt: skip
    stable = res["closed_loop_stable"]
    if "gain_margin_measured_lower" in res:
        lo, up = res["gain_margin_measured_lower"], res["gain_margin_measured_upper"]
        db = min(20 * math.log10(1 / lo) if lo else math.inf, 20 * math.log10(up) if up else math.inf)
        lin = res["gain_margin_db"] if stable else -math.inf
        figs["min_gain_margin_db"] = {"value": min(lin, db), "status": "measured",
                                      "basis": f"linear {lin:.4g} dB, measured {db:.4g} dB"}  # fmt: skip
    if "delay_margin_measured_s" in res:
        dm = res["delay_margin_measured_s"]
        dm = math.inf if dm is None else dm
        lin = res["delay_margin_s"] if stable else -math.inf
        figs["min_delay_margin_s"] = {"value": min(lin, dm), "status": "measured",
                                      "basis": f"linear {lin:.4g} s, measured {dm:.4g} s"}  # fmt: skip
    out = []
    for name, limit in model.spec.requirements.stated().items():
        f = figs.get(name)
        if f is None:
            out.append({"name": name, "limit": limit, "value": None, "ok": False, "status": "unproven",
                        "basis": "neither measured nor proven by analyze"})  # fmt: skip
            continue
        v = f["value"]
        ok = v <= limit if name.startswith("max_") else v >= limit
        out.append({"name": name, "limit": limit, "value": v, "ok": bool(ok), "status": f["status"], "basis": f["basis"]})
    return out


def sigma0_for(spec: Spec, model: Model | None = None) -> float:
    """sigma(0) of the u_n transient: [analysis] sigma0, else the largest |sigma(e(0))| over
    [check] initial_errors (the paper's surface), else the largest |e1(0)|."""
    if spec.analysis.sigma0 is not None:
        return spec.analysis.sigma0
    if model is not None and "p" in model.parts.info:
        return sigma0_default(model)
    return max(abs(e1) for e1, _ in spec.check.initial_errors) or 1.0


def requirement_figures(model: Model, res=None, battery=None, measured=None, results=()) -> dict:
    """``{requirement: {"value", "basis", "status"}}``: the figure each ``[requirements]``
    threshold is judged on -- the worst of the linear (``res``, None where the analysis does not
    apply) and the measured ones (``measured``: the battery's runs; ``results``: the checks run
    before, whose (m) measured the margin points and (l.sim) the sustained amplitude)."""
    exact = bool(res is not None and res["linearisation"]["exact"])
    lin_status = "proven" if exact else "unproven"
    by_id = {r.id: r for r in results}
    out = {}

    # estimation error
    pairs, basis = [], []
    if res is not None:
        lin = max(max(e["gain"], e["closed_loop_gain"]) for e in res["estimation_error_gain"])
        pairs.append((lin, "linear"))
        basis.append(f"linear {lin:.4g}")
    meas = False
    if measured is not None:
        g = [s["measured_gain"] for s in measured["sinusoids"] if "measured_gain" in s]
        if g:
            pairs.append((max(g), "sinusoids"))
            basis.append(f"measured sinusoids {max(g):.4g}")
            meas = True
        sc = measured.get("scenario") or {}
        if sc.get("estimation_error_scenario") is not None:
            pairs.append((sc["estimation_error_scenario"], "scenario"))
            basis.append(f"measured scenario {sc['estimation_error_scenario']:.4g}")
            meas = True
    if pairs:
        out["max_estimation_error_ratio"] = {"value": max(v for v, _ in pairs), "basis": ", ".join(basis),
                                             "status": "measured" if meas else lin_status}  # fmt: skip
    # u_n transient
    pairs, basis, meas = [], [], False
    if res is not None and res["un_transient_peak"] is not None:
        pairs.append(res["un_transient_peak"])
        basis.append(f"linear {res['un_transient_peak']:.4g}")
    if battery is not None and battery.has_un:
        pk = battery.un_peak(sigma0_for(model.spec, model))
        pairs.append(pk["peak"])
        basis.append(f"measured {pk['peak']:.4g} from e(0) = ({pk['sigma0']:.4g}, 0)")
        meas = True
    if pairs:
        out["max_un_peak"] = {"value": max(pairs), "basis": ", ".join(basis), "status": "measured" if meas else lin_status}
    # phase margin: linear only
    if res is not None:
        pm = res["phase_margin_deg"] if res["closed_loop_stable"] else -math.inf
        out["min_phase_margin_deg"] = {"value": pm, "status": lin_status,
                                       "basis": "linear, sampled with one-sample delay" + ("" if exact else
                                                                                          ", frozen (p != q): not a proof")}  # fmt: skip
    # gain and delay margins: linear, and the measured points of (m) at the required values
    points = (by_id["m"].data.get("measured_points") if "m" in by_id else None) or {}
    req = model.spec.requirements
    for name, lin_key, prefix in (("min_gain_margin_db", "gain_margin_db", "gain x"),
                                  ("min_delay_margin_s", "delay_margin_s", "+")):  # fmt: skip
        limit = getattr(req, name)
        lin = None
        if res is not None:
            lin = res[lin_key] if res["closed_loop_stable"] else -math.inf
        held = [v for k, v in points.items() if k.startswith(prefix)]
        if limit is None or (lin is None and not held):
            continue
        basis = [f"linear {lin:.4g}"] if lin is not None else []
        if held:
            basis.append(f"measured loop {'holds' if all(held) else 'FAILS'} at the required "
                         f"{'gain factors' if prefix == 'gain x' else 'extra delay'}")  # fmt: skip
        if held and not all(held):
            value = -math.inf
        elif lin is not None:
            value = lin
        else:
            value = limit  # the measured loop holds at the limit: the margin is at least that
        out[name] = {"value": value, "basis": ", ".join(basis), "status": "measured" if held else lin_status}
    # step overshoot
    pairs, basis, meas = [], [], False
    if res is not None:
        pairs += [res["step_overshoot"], res["step_overshoot_closed_loop"]]
        basis.append(f"linear Gf {res['step_overshoot']:.4g}, linearised loop {res['step_overshoot_closed_loop']:.4g}")
    if measured is not None and "w_hat_overshoot" in measured["step"]:
        pairs.append(measured["step"]["w_hat_overshoot"])
        basis.append(f"measured {measured['step']['w_hat_overshoot']:.4g}")
        meas = True
    if pairs:
        out["max_step_overshoot"] = {"value": max(pairs), "basis": ", ".join(basis),
                                     "status": "measured" if meas else lin_status}  # fmt: skip
    if "l.sim" in by_id and "largest_sustained_amplitude" in by_id["l.sim"].data:
        v = by_id["l.sim"].data["largest_sustained_amplitude"]
        out["max_limit_cycle_amplitude"] = {"value": v, "basis": "measured, battery (a)", "status": "measured"}
    return out
