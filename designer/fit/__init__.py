"""``designer fit``: the plant's parameters from a rig log, with their confidence intervals.

The log (:mod:`.log`) is replayed through the spec's true plant in C (:mod:`.replay`), and the
chosen parameters are fitted by bounded output-error least squares (:mod:`.solve`); the
calibrated spec is the original text with each fitted value set on its own line and commented
with its 95 % interval (:func:`designer.spec.edit.edited_in_place`), every other line kept.
Parameters the log cannot separate are flagged, never given a value (:mod:`.solve`).

Cost: every evaluation is one C run over the whole log, so a fit costs about
(runs) x (rows) x (plant substeps) plant steps; runs are at most
:data:`~designer.fit.solve.MAX_EVALUATIONS` per solve and start, rows at most
:data:`~designer.fit.log.MAX_LOG_ROWS`, unknowns at most :data:`~designer.fit.solve.MAX_UNKNOWNS`.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import DesignerError, SpecError
from ..spec import Spec, parse_spec
from ..spec.edit import edited_in_place
from ..util import strict_json
from ..util.figures import render_all
from ..util.toml_table import check_number
from .figures import CAPTIONS, figure_jobs
from .log import Log, log_from_arrays, parse_columns, read_log
from .replay import INITIAL_STATE, Replay, candidates
from .section import fit_section, format_fit
from .solve import MAX_STARTS, MAX_UNKNOWNS, Unknown, estimate
from .targets import match_targets

__all__ = ["CAPTIONS", "DEFAULT_SPAN", "FIT_JSON", "Log", "Replay", "calibrated_text", "fit", "fit_files", "fit_section",
           "format_fit", "log_from_arrays", "parse_bounds", "parse_columns", "public", "read_log"]

FIT_JSON = "fit.json"
#: a parameter that is not of one sign in the spec (0) is fitted within its value +- this many
#: times max(|value|, 1), cut to its domain; give --bounds for another span
DEFAULT_SPAN = 10.0


def parse_bounds(items) -> dict:
    """``--bounds NAME=LO:HI ...``: ``{name: (lo, hi)}`` (``inf``/``-inf`` for an open end)."""
    out = {}
    for item in items or ():
        name, sep, rng = str(item).partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 2 or not name:
            raise SpecError("--bounds", f"{item!r}: write NAME=LO:HI, e.g. mass=0.5:3")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise SpecError("--bounds", f"{item!r}: LO and HI must be numbers") from None
        if math.isnan(lo) or math.isnan(hi) or not hi > lo:
            raise SpecError("--bounds", f"{item!r}: HI must be greater than LO")
        if name in out:
            raise SpecError("--bounds", f"{name!r} is given twice")
        out[name] = (lo, hi)
    return out


def _domain_ends(domain: dict) -> tuple[float, float]:
    lo = domain.get("gt", domain.get("ge", -math.inf))
    hi = domain.get("le", -math.inf)
    if "lt" in domain:  # an open upper end: just below it (e.g. overlap < 1, where the area map divides by 1 - o)
        hi = domain["lt"] - 1e-9 * max(1.0, abs(domain["lt"]))
    return lo, (hi if hi != -math.inf else math.inf)


def _unknown(name: str, start: float, domain: dict, given) -> Unknown:
    """The unknown ``name`` fitted from ``start``: ``given`` bounds (checked against the domain) or the
    defaults -- (0, inf) for a positive value, (-inf, 0) for a negative one kept negative by its
    domain, :data:`DEFAULT_SPAN` otherwise."""
    dlo, dhi = _domain_ends(domain)
    if given is not None:
        lo, hi = _given_bounds(name, given, domain, dhi)
    else:
        lo, hi = _default_bounds(start, domain, dlo, dhi)
    transform, scale = _coordinate(start, lo, hi)
    return Unknown(name, float(start), float(lo), float(hi), transform, float(scale))


def _given_bounds(name: str, given, domain: dict, dhi: float) -> tuple[float, float]:
    """``--bounds`` of ``name``, each finite end checked against the domain, the upper cut to it."""
    lo, hi = given
    for end in (lo, hi):
        if math.isfinite(end) and not (end == 0.0 and ("gt" in domain or "lt" in domain)):
            try:
                check_number(end, f"--bounds {name}", **domain)
            except SpecError as exc:
                raise SpecError("--bounds", f"{name}={lo:g}:{hi:g}: {exc.message}") from None
    return lo, min(hi, dhi)


def _default_bounds(start: float, domain: dict, dlo: float, dhi: float) -> tuple[float, float]:
    """The bounds of an unknown without ``--bounds`` (:func:`_unknown`)."""
    if start > 0 and dlo >= 0:
        return 0.0, dhi
    if start < 0 and domain.get("lt", domain.get("le", 1.0)) <= 0:
        return -math.inf, 0.0
    span = DEFAULT_SPAN * max(abs(start), 1.0)
    return max(start - span, dlo), min(start + span, dhi)


def _coordinate(start: float, lo: float, hi: float) -> tuple[str, float]:
    """``(transform, scale)`` of an unknown within ``[lo, hi]`` (:class:`~designer.fit.solve.Unknown`)."""
    if lo >= 0 and hi > 0 and (start > 0 or lo > 0):
        return "log", 1.0
    if hi <= 0 and lo < 0 and (start < 0 or hi < 0):
        return "neglog", 1.0
    width = (hi - lo) / 2 if math.isfinite(hi - lo) else 0.0
    return "linear", max(abs(start), width, 1e-12)


def _initial_unknowns(log: Log, given: dict) -> list[Unknown]:
    """``x0`` within x[0] +- the log's position range, ``y0`` within +- its largest step speed
    |x[k+1] - x[k]|/dt (noise included: a generous span); --bounds may give others."""
    span_x = max(float(np.ptp(log.x)), 1e-6)
    span_y = max(float(np.max(np.abs(np.diff(log.x)))) / log.step, 1e-6)
    x0, y0 = float(log.x[0]), 0.0
    return [_unknown("x0", x0, {}, given.get("x0", (x0 - span_x, x0 + span_x))),
            _unknown("y0", y0, {}, given.get("y0", (-span_y, span_y)))]  # fmt: skip


def _chosen(spec: Spec, cands: dict, params) -> list[str]:
    if params:
        names = [p.strip() for p in (params.split(",") if isinstance(params, str) else params) if p.strip()]
        for n in names:
            if n in INITIAL_STATE:
                raise SpecError("--params", f"{n!r} is the initial state: --fit-initial fits x0 and y0")
            if n not in cands:
                hint = (" (input_gain is a knob of the sweep's loop, not a plant parameter: on the rig fit v_half or "
                        "a_max, the valve's volts for full opening and its area)") if n == "input_gain" else ""
                raise SpecError("--params", f"{n!r} is not a parameter of the true plant (one of "
                                            f"{', '.join(list(cands)[:40])}){hint}")  # fmt: skip
        if len(set(names)) != len(names):
            raise SpecError("--params", "a parameter is named twice")
        return names
    names = list(spec.fit.params) or [e.name for e in spec.uncertainty.entries if e.name in cands] or list(cands)
    if len(names) > MAX_UNKNOWNS:
        raise SpecError("--params", f"the plant has {len(names)} parameters; name at most {MAX_UNKNOWNS} to fit")
    return names


def fit(spec: Spec, log: Log | None = None, params=None, bounds: dict | None = None, fit_initial: bool = False,
        starts: int = 1, threads: int | None = None, loop=None, seed: int = 0) -> dict:
    """Fit the plant parameters ``params`` (default: ``[fit] params``, else the ``[uncertainty]``
    entries that are plant parameters, else every one) of ``spec`` to ``log`` -- or, without a
    log, to the spec's ``[fit.targets]`` (:mod:`designer.fit.targets`); returns the document
    ``fit.json`` holds, with ``"_"`` entries for the files (:func:`fit_files`).

    Parameters
    ----------
    spec : designer.spec.Spec
    log : designer.fit.log.Log, optional
    params : str or sequence of str, optional
        ``"mass,beta"`` or a list.
    bounds : dict, optional
        ``{name: (lo, hi)}`` (:func:`parse_bounds`).
    fit_initial : bool
        Also fit the initial position and velocity x0, y0.
    starts : int
        Starting points of the solver (:func:`designer.fit.solve.estimate`), at most
        :data:`~designer.fit.solve.MAX_STARTS`.
    threads : int, optional
        Model runs at once for the Jacobian (default: the cores, at most 4).
    loop : designer.engine.Loop, optional
        The compiled loop of ``spec``, when the caller has it.
    seed : int
        Of the extra starts.
    """
    if not 1 <= int(starts) <= MAX_STARTS:
        raise SpecError("--starts", f"must be from 1 to {MAX_STARTS}, got {starts}")
    bounds = dict(bounds or {})
    cands = candidates(spec)
    names = _chosen(spec, cands, params)
    for n in bounds:
        if n not in names and not (fit_initial and n in INITIAL_STATE):
            raise SpecError("--bounds", f"{n!r} is not fitted (fitted: {', '.join(names)})")
    unknowns = [_unknown(n, cands[n].value, cands[n].domain, bounds.get(n)) for n in names]
    threads = threads or max(1, min(4, os.cpu_count() or 1))
    if log is None:
        if fit_initial:
            raise SpecError("--fit-initial", "fits a log's initial state; the targets run the scenario's own")
        return _target_fit(spec, unknowns, cands, threads, int(starts), seed, loop)
    if fit_initial:
        unknowns += _initial_unknowns(log, bounds)
    replay = Replay(spec, log, loop=loop)
    penalty = 10.0 * float(np.ptp(log.x)) + 1e-3  # a sample the model did not reach: far off, but finite

    def residuals(values):
        r = replay.positions(values) - log.x
        r[~np.isfinite(r)] = penalty
        return r

    start = residuals({u.name: u.start for u in unknowns})
    extra = {} if replay.diff_step is None else {"diff_step": replay.diff_step}
    est = estimate(residuals, unknowns, threads=threads, starts=int(starts), seed=seed, **extra)
    r = est.pop("residuals")
    values = est.pop("values")
    model = replay.positions(values)
    first = replay.positions({u.name: u.start for u in unknowns})
    doc = {
        "name": spec.name,
        "log": {"source": log.source, "rows": log.rows, "step": log.step, "duration": log.duration,
                "ignored_columns": list(log.extra)},
        "replay": {"mode": replay.mode, "how": replay.describe(),
                   "ude_off_at": replay.ude_off_at if math.isfinite(replay.ude_off_at) else None},
        "solver": _solver(est, starts, threads),
        **est,
        "residual_rms_start": float(math.sqrt(float(start @ start) / len(start))),
        "initial_state": {k: values.get(k, replay.base[k]) for k in INITIAL_STATE},
        "calibrated_spec": f"{spec.name}.toml",
    }
    doc["_"] = {"t": log.t - log.t[0], "x": log.x, "model": model, "start": first, "residuals": r}
    doc["_calibrated"] = calibrated_text(spec, doc, cands)
    return doc


def _solver(est: dict, starts: int, threads: int) -> dict:
    return {"method": "scipy.optimize.least_squares (trf, bounds), forward-difference Jacobian in threads",
            "starts": int(starts), "threads": threads, "runs": est.pop("runs"), "seconds": est.pop("seconds"),
            "tried": est.pop("starts")}  # fmt: skip


def _target_fit(spec, unknowns, cands, threads, starts, seed, loop) -> dict:
    """The fit to ``[fit.targets]`` (:func:`designer.fit.targets.match_targets`) as a fit document:
    ``log`` null, ``targets`` each stated value with the model's at the start and fitted; the
    residuals are in tolerances."""
    est = match_targets(spec, unknowns, threads, starts, seed, loop)
    est.pop("residuals")
    est.pop("values")
    targets, start = est.pop("targets"), est.pop("residual_rms_start")
    doc = {
        "name": spec.name,
        "log": None,
        "replay": {"mode": "summary targets", "how": ("the [simulation] scenario in C (its duration, reference, "
                                                      "estimator_off_at, settle_time, noise and seed), each target's "
                                                      "residual (model - value)/tolerance")},
        "solver": _solver(est, starts, threads),
        **est,
        "residual_rms_start": start,
        "targets": targets,
        "calibrated_spec": f"{spec.name}.toml",
    }
    doc["_"] = None
    doc["_calibrated"] = calibrated_text(spec, doc, cands)
    return doc


def _note(name: str, entry: dict, doc: dict) -> str:
    lo, hi = entry["interval_95"] if entry["interval_95"] else (None, None)
    if entry["identifiable"]:
        return f"designer fit: 95 % interval [{lo:.6g}, {hi:.6g}] (was {entry['start']:.6g})"
    group = next((g for g in doc["identifiability"]["groups"] if name in g["params"]), None)
    if group and group.get("combination"):
        lo, hi = group["interval_95"]
        what = f"only {group['combination']} = {group['value']:.6g} (95 % [{lo:.6g}, {hi:.6g}]) is"
        if name in group["carrier"]:
            return f"designer fit: not identifiable alone, {what} -- set to carry it, the others kept"
        return f"designer fit: not identifiable alone, {what} -- kept at the spec's value"
    return "designer fit: not identifiable from this log -- kept at the spec's value"


def calibrated_text(spec: Spec, doc: dict, cands: dict | None = None) -> str:
    """The calibrated spec: ``spec``'s text with every fitted parameter set in place, its line
    commented with the 95 % interval (or why it was kept), read back through the spec reader."""
    cands = cands or candidates(spec)
    values, notes = {}, {}
    for name, entry in doc["params"].items():
        if name not in cands:
            continue  # the initial state: the log's, not the plant's
        path = cands[name].path
        v = entry["value"] if entry["identifiable"] else entry.get("calibrated", entry["start"])
        values[path] = float(v)
        notes[path] = _note(name, entry, doc)
    source = (f"{doc['log']['source']} ({doc['log']['rows']} samples, {doc['replay']['mode']})" if doc["log"] else
              f"the [fit.targets] of {spec.origin or spec.name} (residuals in tolerances)")  # fmt: skip
    header = (f"calibrated by designer fit from {source}: residual rms {doc['residual_rms']:.4g} (at the spec's "
              f"values {doc['residual_rms_start']:.4g}); fit.json has the intervals and correlations")  # fmt: skip
    text = edited_in_place(spec.source, values, notes=notes, header=header)
    try:
        parse_spec(text.encode("utf-8"), origin=f"{spec.name}.toml (calibrated)")
    except SpecError as exc:
        raise DesignerError(f"the calibrated spec does not read back ({exc.key}: {exc.message})") from None
    return text


def public(doc: dict) -> dict:
    """The document without the arrays and the calibrated text (what ``fit.json`` and ``--json`` hold)."""
    return {k: v for k, v in doc.items() if not k.startswith("_")}


def fit_files(doc: dict) -> dict:
    """``{file name: text or bytes}`` of a fit: the calibrated spec, ``fit.json`` and the figures
    (:func:`designer.fit.figures.figure_jobs`, drawn here)."""
    jobs = figure_jobs(doc)
    pngs = render_all([(build, ()) for _, build in jobs])
    files = {doc["calibrated_spec"]: doc["_calibrated"]}
    files.update({name: data for (name, _), data in zip(jobs, pngs)})
    files[FIT_JSON] = strict_json.dumps(dict(public(doc), figures=[name for name, _ in jobs])) + "\n"
    return files
