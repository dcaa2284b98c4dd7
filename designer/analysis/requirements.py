"""The figure each ``[requirements]`` threshold is judged on: the worst of the linear and the
measured ones, with what it rests on (``basis``) and how it was earned (``status``)."""

from __future__ import annotations

import math

from ..laws.ntsm_ude import NtsmUdeRecord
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
    if model is not None and isinstance(model.parts.record, NtsmUdeRecord):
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
    figures = [("max_estimation_error_ratio", _estimation_error(res, measured, lin_status)),
               ("max_un_peak", _un_peak(model, res, battery, lin_status)),
               ("min_phase_margin_deg", _phase_margin(res, exact, lin_status))]  # fmt: skip
    # gain and delay margins: linear, and the measured points of (m) at the required values
    points = (by_id["m"].data.get("measured_points") if "m" in by_id else None) or {}
    req = model.spec.requirements
    for name, lin_key, prefix in (("min_gain_margin_db", "gain_margin_db", "gain x"),
                                  ("min_delay_margin_s", "delay_margin_s", "+")):  # fmt: skip
        figures.append((name, _margin(getattr(req, name), res, lin_key, prefix, points, lin_status)))
    figures.append(("max_step_overshoot", _step_overshoot(res, measured, lin_status)))
    figures.append(("max_limit_cycle_amplitude", _limit_cycle(by_id)))
    return {name: fig for name, fig in figures if fig is not None}


def _estimation_error(res, measured, lin_status) -> dict | None:
    """The estimation error ratio: the worst of the linear |E| and linearised loop at the
    disturbance frequencies, the measured sinusoids and the measured scenario."""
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
    if not pairs:
        return None
    return {"value": max(v for v, _ in pairs), "basis": ", ".join(basis), "status": "measured" if meas else lin_status}


def _un_peak(model, res, battery, lin_status) -> dict | None:
    """The u_n transient peak: the worst of the linear one and the battery's measured one."""
    pairs, basis, meas = [], [], False
    if res is not None and res["un_transient_peak"] is not None:
        pairs.append(res["un_transient_peak"])
        basis.append(f"linear {res['un_transient_peak']:.4g}")
    if battery is not None and battery.has_un:
        pk = battery.un_peak(sigma0_for(model.spec, model))
        pairs.append(pk["peak"])
        basis.append(f"measured {pk['peak']:.4g} from e(0) = ({pk['sigma0']:.4g}, 0)")
        meas = True
    if not pairs:
        return None
    return {"value": max(pairs), "basis": ", ".join(basis), "status": "measured" if meas else lin_status}


def _phase_margin(res, exact, lin_status) -> dict | None:
    """The phase margin: linear only (the sampled loop with one-sample delay)."""
    if res is None:
        return None
    pm = res["phase_margin_deg"] if res["closed_loop_stable"] else -math.inf
    return {"value": pm, "status": lin_status,
            "basis": "linear, sampled with one-sample delay" + ("" if exact else ", frozen (p != q): not a proof")}  # fmt: skip


def _margin(limit, res, lin_key, prefix, points, lin_status) -> dict | None:
    """The gain or the delay margin (``lin_key`` of the linear figures) against its ``limit``:
    the linear one, and whether the measured loop holds at the points of (m) named ``prefix...``."""
    lin = None
    if res is not None:
        lin = res[lin_key] if res["closed_loop_stable"] else -math.inf
    held = [v for k, v in points.items() if k.startswith(prefix)]
    if limit is None or (lin is None and not held):
        return None
    basis = [f"linear {lin:.4g}"] if lin is not None else []
    if held:
        basis.append(f"measured loop {'holds' if all(held) else 'FAILS'} at the required "
                     f"{'gain factors' if prefix == 'gain x' else 'extra delay'}")  # fmt: skip
    return {"value": _margin_value(limit, lin, held), "basis": ", ".join(basis),
            "status": "measured" if held else lin_status}  # fmt: skip


def _margin_value(limit, lin, held):
    """A margin's figure: none when the measured loop fails at a point of ``held``, else the
    linear one ``lin``, else (the measured loop holds) the ``limit``."""
    if held and not all(held):
        return -math.inf
    if lin is not None:
        return lin
    return limit  # the measured loop holds at the limit: the margin is at least that


def _step_overshoot(res, measured, lin_status) -> dict | None:
    """The w_hat overshoot for a step in w: the worst of Gf, the linearised loop and measured."""
    pairs, basis, meas = [], [], False
    if res is not None:
        pairs += [res["step_overshoot"], res["step_overshoot_closed_loop"]]
        basis.append(f"linear Gf {res['step_overshoot']:.4g}, linearised loop {res['step_overshoot_closed_loop']:.4g}")
    if measured is not None and "w_hat_overshoot" in measured["step"]:
        pairs.append(measured["step"]["w_hat_overshoot"])
        basis.append(f"measured {measured['step']['w_hat_overshoot']:.4g}")
        meas = True
    if not pairs:
        return None
    return {"value": max(pairs), "basis": ", ".join(basis), "status": "measured" if meas else lin_status}


def _limit_cycle(by_id) -> dict | None:
    """The largest sustained amplitude check (l.sim) measured, when it ran: the worst of its
    declared worlds (``data.worlds``, :func:`designer.checks.measured.combine_worlds`)."""
    if "l.sim" in by_id and "largest_sustained_amplitude" in by_id["l.sim"].data:
        data = by_id["l.sim"].data
        per = [(w["data"]["largest_sustained_amplitude"], w["name"]) for w in data.get("worlds", [])
               if "largest_sustained_amplitude" in w["data"]]  # fmt: skip
        v, where = max(per) if per else (data["largest_sustained_amplitude"], "nominal")
        return {"value": v, "basis": f"measured, battery (a), worst world {where}", "status": "measured"}
    return None
