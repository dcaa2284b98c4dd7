"""``designer simulate``: the closed loop of one law, or of all six (and both estimators).

``simulate(spec, compare_all, out_dir)`` prepares each law (controller and loop generated and
compiled), runs the loops in C -- two at a time, one per core; ctypes releases the GIL --
computes the metrics at the full sample rate, runs the high-accuracy RK4 reference of each loop
to measure the discretisation error and the plant solver's convergence (the plant step halved), cross-checks the main law's C loop against the same loop
around the Python reference, and writes Figures 1-10 and ``metrics.json`` into out_dir.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..build import manifest
from ..checks import run_checks
from ..engine import Loop
from ..errors import DesignerError
from ..laws import LAWS, VARIANTS, variant_key
from ..measured.robustness import start as start_measurement
from ..spec import Spec
from ..util.files import sha256
from ..util.progress import Progress
from ..util.toml_write import dumps
from . import figures, metrics
from .reference import plant_convergence, reference_run
from .surface import sigma_surface

__all__ = ["simulate", "variants", "switch_off_metrics", "PYTHON_CHECK_SAMPLES"]

#: samples of the main loop run again around the Python reference (the loop's world and
#: controller printed in Python), compared column by column with the C engine's run
PYTHON_CHECK_SAMPLES = 10_000


def variants(spec: Spec, compare_all):
    """(key, spec) of every law to simulate; the spec's own law first, as written; with
    ``compare_all`` every variant of the registry (:data:`designer.laws.VARIANTS`), in order.

    Parameters
    ----------
    spec : designer.spec.Spec
        A spec with a ``[simulation]``.
    compare_all : bool or collection of str
        ``True``: every variant; ``False``: the spec's law alone; a collection of variant keys
        (``"fosm"``, ``"ntsm_ude_classical"``, ...): the spec's law and those, in registry order.

    Returns
    -------
    list of (str, designer.spec.Spec)

    Raises
    ------
    ValueError
        A key of ``compare_all`` is no variant of the registry.
    """
    main = variant_key(spec.law, spec.gains)
    out = [(main, spec)]
    if not compare_all:
        return out
    wanted = None
    if not isinstance(compare_all, bool):
        wanted = set(compare_all)
        unknown = sorted(wanted - {v.key for v in VARIANTS})
        if unknown:
            raise ValueError(f"not a law of the comparison: {', '.join(map(repr, unknown))} (one of "
                             f"{', '.join(v.key for v in VARIANTS)})")  # fmt: skip
    for v in VARIANTS:
        if v.key == main or (wanted is not None and v.key not in wanted):
            continue
        if v.law == spec.law:
            gains = dict(spec.gains)
        elif v.law in spec.simulation.compare:
            gains = dict(spec.simulation.compare[v.law])
        else:
            gains = LAWS[v.law].default_gains()
        gains.update(v.forced)
        out.append((v.key, _variant_spec(spec, v.key, v.law, gains)))
    return out


def _controller_table(law: str, gains: dict) -> dict:
    """The ``[controller]`` table that reads back to ``gains`` of ``law``."""
    if law == "ntsm_ude":
        filt = {"order": gains["order"], "T": gains["T"], **({"k": gains["k"]} if gains.get("k") is not None else {})}
        return {"law": law, "p": gains["p"], "q": gains["q"], "rho": gains["rho"], "estimator": gains["estimator"],
                "filter": filt}  # fmt: skip
    return {"law": law, **gains}


def _variant_spec(spec: Spec, key: str, law: str, gains: dict) -> Spec:
    """The spec of a comparison law: the spec's own, its [controller] replaced -- with that text as
    its source and hash, so that the variant's manifest and file headers describe what was
    generated (the name keeps the spec's prefix, beyond the loader's length limit)."""
    doc = tomllib.loads(spec.source)
    doc["name"] = f"{spec.name}_{key}"
    doc["controller"] = _controller_table(law, gains)
    doc.get("simulation", {}).pop("compare", None)
    text = dumps(doc, header=f"{spec.name}'s spec with the comparison law {key} (designer simulate --compare all)")
    return dataclasses.replace(spec, name=doc["name"], law=law, gains=gains, source=text,
                               sha256=sha256(text))


def simulate(spec: Spec, compare_all=False, out_dir="designer-out/sim", python_check=True, reference=True, progress=True,
             figures_on=True, checks=True, main_checks=None, logs=None, studies=()):
    """The [simulation] scenario in closed loop: the spec's law, or with ``compare_all`` every
    variant (or the variants it names, :func:`variants`); metrics, the RK4 reference, the
    Python cross-check, Figures 1-10 and ``metrics.json`` in ``out_dir``.  Returns the metrics
    document; ``logs``, a dict, receives each law's time series: ``logs[key] = (columns, log)``,
    one row per sample (:attr:`designer.engine.Loop.columns` name the columns).

    ``checks``: run every variant's checks (their batteries all start at once and run while the
    proofs are made); ``main_checks``: the spec's own law's results when the caller has them.
    ``reference``: the RK4 reference of every loop (True), of the spec's own law only
    (``"main"``), or none.  The Python cross-check covers the first
    :data:`PYTHON_CHECK_SAMPLES` samples.  ``studies``: callables ``study(spec, loop, columns, log) ->
    {key: document} | None`` run on the spec's own law's loop and log, whose documents join the
    metrics (the layer above supplies them, e.g. the switch-off decomposition of
    :mod:`designer.studies.switch_off`)."""
    with_checks = checks
    if spec.simulation is None:
        raise DesignerError("the spec has no [simulation] section (docs/spec.md lists its keys)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    todo = variants(spec, compare_all)
    n = int(round(spec.simulation.duration / spec.sample_time))
    off = spec.simulation.estimator_off_at
    off = math.inf if off is None else off
    n_ref = {True: len(todo), "main": 1}.get(reference, 0)
    bar = Progress(len(todo) * 2 + n_ref + (1 if python_check else 0) + 1, "simulate") if progress else None
    tick = (lambda what: bar.step(what)) if bar else (lambda what: None)

    loops = [Loop(sp_, compile=False) for _, sp_ in todo]
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compilers run in parallel
        list(pool.map(Loop.compile, loops))
    checks = {}
    if main_checks is not None:
        checks[todo[0][0]] = list(main_checks)
    # every battery at once: C in the background while the proofs are made
    pending = {key: start_measurement(loop.spec, loop.model, loop.ir)
               for (key, _), loop in zip(todo, loops) if with_checks and key not in checks}  # fmt: skip
    for (key, sp_), loop in zip(todo, loops):
        if key not in checks:  # None: not checked in this run (the manifest and metrics say so)
            checks[key] = run_checks(loop.model, loop.ir, pending=pending[key]) if with_checks else None
        code = loop.write(out / "code" / key)
        (code / "manifest.json").write_text(manifest(sp_, loop.model, checks[key],
                                                     {k: v for k, v in loop.print_sources().items() if "_sim" not in k}))
        tick(f"generated {key}")
    wall0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda lp: lp.run(n, cols=None, ude_off_at=off, timed=True), loops))
    wall = time.perf_counter() - wall0
    loop_seconds = sum(dt for _, dt in results)
    steps = sum(len(log) for log, _ in results)
    runs, laws = [], {}
    for (key, _), lp, (log, dt) in zip(todo, loops, results):
        names = {s.name for s in lp.model.parts.signals}
        has_est, has_sigma = "w_hat" in names, "sigma" in names
        col = lp.col
        band = metrics.settling_band(spec, log[:, col["e1"]], log[:, col["xd"]])
        m = metrics.compute(log, lp.columns, spec.sample_time, band, has_est)
        m["law"] = lp.model.parts.title
        m["checks"] = {r.id: r.severity for r in checks[key]} if checks[key] is not None else None
        m["diverged_at_sample"] = None if len(log) == n else len(log)
        if m["diverged_at_sample"] is not None:  # a run that stopped on a non-finite row never settled
            m["settling_time"] = None
        laws[key] = m
        runs.append((key, lp.columns, log, m, has_sigma, has_est))
        if logs is not None:
            logs[key] = (tuple(lp.columns), log)
        tick(f"metrics {key}")
    # the figures are drawn in forked processes while the reference and the cross-check run
    surface = sigma_surface(loops[0].model) if figures_on else None
    fig_jobs = figures.figure_jobs(runs, getattr(spec, "units", None), surface) if figures_on else []
    if spec.io is not None and figures_on:
        fig_jobs += figures.rig_figure_jobs(runs[0], spec)
    drawing = figures.start(fig_jobs) if fig_jobs else None
    if reference:
        for (key, _), lp, (log, _) in list(zip(todo, loops, results))[:n_ref]:
            t, xr, yr, ur = reference_run(lp, len(log), off)
            m = len(xr)
            col = lp.col
            dx = np.abs(log[:m, col["x"]] - xr)
            e1r = xr - log[:m, col["xd"]]
            laws[key]["discretisation"] = {
                "max_abs_x_error": float(np.max(dx)),
                "l2_rk4_reference": math.sqrt(float(np.sum(e1r * e1r)) / m),
                "reference_seconds": m * spec.sample_time,
            }
            laws[key]["discretisation"].update(plant_convergence(lp, log, off, _windows(spec)))
            tick(f"RK4 reference {key}")
    cross = None
    if python_check:
        key, lp, (log, _) = todo[0][0], loops[0], results[0]
        t0 = time.perf_counter()
        py = lp.run_python(min(len(log), PYTHON_CHECK_SAMPLES), off)
        py_seconds = time.perf_counter() - t0
        m = min(len(py), len(log))
        diff = np.abs(py[:m] - log[:m])
        scale = np.maximum(np.max(np.abs(log[:m]), axis=0), 1e-300)
        cross = {
            "law": key,
            "samples": int(m),
            "max_abs_difference": float(np.max(diff)),
            "max_rel_difference": float(np.max(np.max(diff, axis=0) / scale)),
            "python_steps_per_s": m / py_seconds,
        }
        tick("Python loop cross-check")
    files = drawing.write(out) if drawing is not None else []
    experiment = None
    if spec.simulation.estimator_off_at is not None:
        experiment = switch_off_metrics(spec, loops[0].columns, results[0][0])
    for study in studies:
        found = study(spec, loops[0], loops[0].columns, results[0][0])
        if found:
            experiment = {**(experiment or {}), **found}
    tick("figures")
    doc = {
        "laws": laws,
        "scenario": {
            "name": spec.name,
            "duration": spec.simulation.duration,
            "sample_time": spec.sample_time,
            "x0": spec.simulation.x0,
            "y0": spec.simulation.y0,
            "reference": spec.simulation.reference_text,
            "disturbance": spec.simulation.disturbance_text,
            "true_plant": {"f": spec.simulation.plant.f_text, "g": spec.simulation.plant.g_text,
                           "params": spec.simulation.plant.params},
            "nominal_plant": {"f": spec.plant.f_text, "g": spec.plant.g_text, "params": spec.plant.params},
            "estimator_off_at": spec.simulation.estimator_off_at,
        },
        "engine": {
            "closed_loop_steps": steps,
            "loop_seconds": loop_seconds,  # summed over the laws (each loop's own time)
            "wall_seconds": wall,  # the parallel section, two loops at a time
            "steps_per_s": steps / wall if wall > 0 else None,
            "steps_per_s_single_thread": steps / loop_seconds if loop_seconds > 0 else None,
            "threads": 2,
            "python_cross_check": cross,
        },
        "figures": files,
        "definitions": metrics.DEFINITIONS,
    }
    if experiment is not None:
        doc.update(experiment)
    (out / "metrics.json").write_text(json.dumps(doc, indent=2, default=_jsonable) + "\n")
    return doc


def switch_off_metrics(spec, columns, log):
    """The experiment of Figs. 12-13: e1 over the settled part of each phase (m).

    With the estimator: [settle_time, estimator_off_at); without: [estimator_off_at +
    settle_time, end).  RMS and mean, as the paper reports a (mean) error with the estimator off.
    """
    col = {c: i for i, c in enumerate(columns)}
    t, e1 = log[:, col["t"]], log[:, col["e1"]]
    off, settle = spec.simulation.estimator_off_at, spec.simulation.settle_time
    on = (t >= settle) & (t < off)
    no = t >= off + settle
    out = {"experiment": {"estimator_off_at": off, "settle_time": settle,
                          "window_with_estimator": [settle, off], "window_without_estimator": [off + settle,
                                                                                                float(t[-1])]}}  # fmt: skip
    for key, m in (("with", on), ("without", no)):
        out[f"e1_rms_{key}_estimator"] = float(np.sqrt(np.mean(e1[m] ** 2))) if m.any() else None
        out[f"e1_mean_{key}_estimator"] = float(np.mean(e1[m])) if m.any() else None
    return out


def _windows(spec):
    """The experiment's phases as e1 RMS windows (switch_off_metrics'), when it has them."""
    off, settle = spec.simulation.estimator_off_at, spec.simulation.settle_time
    if off is None:
        return None
    return {"with_estimator": (settle, off), "without_estimator": (off + settle, math.inf)}


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    raise TypeError(type(v).__name__)
