"""``designer simulate``: the closed loop of one law, or of all six (and both estimators).

``simulate(spec, compare_all, out_dir)`` prepares each law (controller and loop generated and
compiled), runs the loops in C -- two at a time, one per core; ctypes releases the GIL --
computes the metrics at the full sample rate, runs the high-accuracy RK4 reference of each loop
to measure the discretisation error and the plant solver's convergence (the plant step halved), cross-checks the main law's C loop against the same loop
around the Python reference, and writes Figures 1-10 and ``metrics.json`` into out_dir.
"""

from __future__ import annotations

import dataclasses
import math
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..build import manifest
from ..checks import run_checks
from ..engine import Loop, plant_error
from ..errors import DesignerError
from ..laws import LAWS, VARIANTS, variant_key
from ..measured.robustness import start as start_measurement
from ..spec import Spec
from ..util import strict_json
from ..util.files import sha256, staged_directory
from ..util.progress import Progress
from ..util.toml_write import dumps
from . import figures, metrics
from .reference import plant_convergence, reference_run
from .surface import sigma_surface

__all__ = ["simulate", "variants", "switch_off_metrics", "PYTHON_CHECK_SAMPLES"]

#: samples of the main loop run again around the Python reference (the loop's world and
#: controller printed in Python), compared column by column with the C engine's run
PYTHON_CHECK_SAMPLES = 10_000


def variants(spec: Spec, compare_all, tuned=None):
    """(key, spec) of every law to simulate; the spec's own law first, as written; with
    ``compare_all`` every variant of the registry (:data:`designer.laws.VARIANTS`), in order;
    with ``tuned`` (:class:`designer.sim.tuned.Tuned`) every law that has a tuned design at its
    tuned gains (the spec's own law: its tuned spec).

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
    out = [(main, tuned.specs[main] if tuned is not None and main in tuned.specs else spec)]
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
        sensing = spec.differentiator
        if tuned is not None and tuned.gains(v.key) is not None:
            gains, sensing = tuned.gains(v.key), tuned.differentiator(v.key)
        gains.update(v.forced)
        out.append((v.key, _variant_spec(spec, v.key, v.law, gains, sensing)))
    return out


def _variant_spec(spec: Spec, key: str, law: str, gains: dict, sensing=None) -> Spec:
    """The spec of a comparison law: the spec's own, its [controller] replaced (and its
    [differentiator], by ``sensing``, when that law's tuned design has its own) -- with that text
    as its source and hash, so that the variant's manifest and file headers describe what was
    generated (the name keeps the spec's prefix, beyond the loader's length limit)."""
    doc = tomllib.loads(spec.source)
    doc["name"] = f"{spec.name}_{key}"
    doc["controller"] = {"law": law, **LAWS[law].to_table(gains)}
    sensing = spec.differentiator if sensing is None else sensing
    if sensing is not None and sensing != spec.differentiator:
        doc["differentiator"] = {"kind": sensing.kind, **sensing.values}
    doc.get("simulation", {}).pop("compare", None)
    text = dumps(doc, header=f"{spec.name}'s spec with the comparison law {key} (designer simulate --compare all)")
    return dataclasses.replace(spec, name=doc["name"], law=law, gains=gains, differentiator=sensing, source=text,
                               sha256=sha256(text))


@dataclass
class _Law:
    """One law of the simulation: its variant key, spec, compiled loop and check results (None:
    not checked in this run -- the manifest and the metrics say so)."""

    key: str
    spec: Spec
    loop: Loop
    checks: list | None = None
    log: np.ndarray | None = None
    seconds: float = 0.0


def _prepare(todo, built, with_checks, out, tick) -> list[_Law]:
    """Compile every law's loop (two compilers at a time), run the checks that are asked for --
    every battery at once, C in the background while the proofs are made -- and write each law's
    code and manifest under ``out/code``.  The spec's own law reuses ``built`` (model, lowered step,
    checks) when the caller has it."""
    laws = []
    for i, (key, sp_) in enumerate(todo):
        mine = built if i == 0 and built is not None else None
        loop = Loop(sp_, mine.model, mine.ir, compile=False) if mine is not None else Loop(sp_, compile=False)
        laws.append(_Law(key, sp_, loop, list(mine.checks) if mine is not None else None))
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compilers run in parallel
        list(pool.map(lambda law: law.loop.compile(), laws))
    unchecked = [law for law in laws if law.checks is None] if with_checks else []
    pending = {law.key: start_measurement(law.spec, law.loop.model, law.loop.ir) for law in unchecked}
    for law in laws:
        if law.key in pending:
            law.checks = run_checks(law.loop.model, law.loop.ir, pending=pending[law.key])
        code = law.loop.write(out / "code" / law.key)
        sources = {k: v for k, v in law.loop.print_sources().items() if "_sim" not in k}
        (code / "manifest.json").write_text(manifest(law.spec, law.loop.model, law.checks, sources))
        tick(f"generated {law.key}")
    return laws


def _run(laws, n, off) -> tuple[float, int, float]:
    """Run every loop, two at a time (ctypes releases the GIL); (wall s, steps, summed loop s)."""
    wall0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda law: law.loop.run(n, cols=None, ude_off_at=off, timed=True), laws))
    wall = time.perf_counter() - wall0
    for law, (log, dt) in zip(laws, results):
        law.log, law.seconds = log, dt
    return wall, sum(len(law.log) for law in laws), sum(law.seconds for law in laws)


def _law_metrics(spec, law: _Law, n: int) -> dict:
    """The metrics of one law's run (:mod:`.metrics`), its checks' severities and where it stopped."""
    lp, log = law.loop, law.log
    names = {s.name for s in lp.model.parts.signals}
    band = metrics.settling_band(spec, plant_error(log, lp.columns), log[:, lp.col["xd"]])
    m = metrics.compute(log, lp.columns, spec.sample_time, band, "w_hat" in names)
    m["law"] = lp.model.parts.title
    m["checks"] = {r.id: r.severity for r in law.checks} if law.checks is not None else None
    m["diverged_at_sample"] = None if len(log) == n else len(log)
    if m["diverged_at_sample"] is not None:  # a run that stopped on a non-finite row never settled
        m["settling_time"] = None
    e1 = plant_error(log, lp.columns)
    m.update(metrics.tracking_split(e1, spec.sample_time, metrics.transient_end(spec), n, log[:, lp.col["u"]],
                                    log[:, lp.col["u_raw"]]))  # fmt: skip
    m["saturated"] = m["saturated_fraction"] > 0.0
    m["gains"] = LAWS[law.spec.law].to_table(law.spec.gains)
    if law.spec.law == "ntsm_ude" and len(e1):
        rec = LAWS[law.spec.law].gain_record(law.spec.gains)
        m["l2_surface"] = metrics.sliding_l2(float(e1[0]), rec.p, rec.q, rec.beta, n * spec.sample_time)
    return m


def _discretisation(spec, law: _Law, off) -> dict:
    """The RK4 reference of one loop: the discretisation error and the plant solver's convergence."""
    lp, log = law.loop, law.log
    _, xr, _, _ = reference_run(lp, len(log), off)
    m = len(xr)
    dx = np.abs(log[:m, lp.col["x"]] - xr)
    e1r = xr - log[:m, lp.col["xd"]]
    out = {
        "max_abs_x_error": float(np.max(dx)),
        "l2_rk4_reference": math.sqrt(float(np.sum(e1r * e1r)) / m),
        "reference_seconds": m * spec.sample_time,
    }
    out.update(plant_convergence(lp, log, off, _windows(spec)))
    return out


def _python_cross_check(law: _Law, off) -> dict:
    """The first :data:`PYTHON_CHECK_SAMPLES` samples of the loop around the Python reference,
    compared column by column with the C engine's run."""
    lp, log = law.loop, law.log
    t0 = time.perf_counter()
    py = lp.run_python(min(len(log), PYTHON_CHECK_SAMPLES), off)
    py_seconds = time.perf_counter() - t0
    m = min(len(py), len(log))
    diff = np.abs(py[:m] - log[:m])
    scale = np.maximum(np.max(np.abs(log[:m]), axis=0), 1e-300)
    return {
        "law": law.key,
        "samples": int(m),
        "max_abs_difference": float(np.max(diff)),
        "max_rel_difference": float(np.max(np.max(diff, axis=0) / scale)),
        "python_steps_per_s": m / py_seconds,
    }


def _scenario(spec) -> dict:
    sim = spec.simulation
    return {
        "name": spec.name,
        "duration": sim.duration,
        "sample_time": spec.sample_time,
        "x0": sim.x0,
        "y0": sim.y0,
        "reference": sim.reference_text,
        "disturbance": sim.disturbance_text,
        "true_plant": {"f": sim.plant.f_text, "g": sim.plant.g_text, "params": sim.plant.params},
        "nominal_plant": {"f": spec.plant.f_text, "g": spec.plant.g_text, "params": spec.plant.params},
        "estimator_off_at": sim.estimator_off_at,
    }


def _studies(spec, main: _Law, studies) -> dict | None:
    """The estimator switch-off experiment's windows and the documents of ``studies``."""
    experiment = None
    if spec.simulation.estimator_off_at is not None:
        experiment = switch_off_metrics(spec, main.loop.columns, main.log)
    for study in studies:
        found = study(spec, main.loop, main.loop.columns, main.log)
        if found:
            experiment = {**(experiment or {}), **found}
    return experiment


def _draw(spec, runs, laws, figures_on):
    """Start drawing Figures 1-10 (and the rig's) in forked processes; None when not asked."""
    if not figures_on:
        return None
    jobs = figures.figure_jobs(runs, getattr(spec, "units", None), sigma_surface(laws[0].loop.model))
    if spec.io is not None:
        jobs += figures.rig_figure_jobs(runs[0], spec)
    return figures.start(jobs) if jobs else None


def simulate(spec: Spec, compare_all=False, out_dir="designer-out/sim", python_check=True, reference=True, progress=True,
             figures_on=True, checks=True, built=None, logs=None, studies=(), tuned=None):
    """The [simulation] scenario in closed loop: the spec's law, or with ``compare_all`` every
    variant (or the variants it names, :func:`variants`); metrics, the RK4 reference, the
    Python cross-check, Figures 1-10 and ``metrics.json`` in ``out_dir``.  Returns the metrics
    document; ``logs``, a dict, receives each law's time series: ``logs[key] = (columns, log)``,
    one row per sample (:attr:`designer.engine.Loop.columns` name the columns).

    ``built``: the spec's own :class:`designer.build.Build` when the caller has it -- its model,
    lowered step and check results are used, not made again.  ``checks``: run the checks of every
    variant that has none (their batteries all start at once and run while the proofs are made).
    ``reference``: the RK4 reference of every loop (True), of the spec's own law only
    (``"main"``), or none.  The Python cross-check covers the first
    :data:`PYTHON_CHECK_SAMPLES` samples.  ``studies``: callables ``study(spec, loop, columns, log) ->
    {key: document} | None`` run on the spec's own law's loop and log, whose documents join the
    metrics (the layer above supplies them, e.g. the switch-off decomposition of
    :mod:`designer.studies.switch_off`).  ``tuned``: a :class:`designer.sim.tuned.Tuned` -- every
    law with a tuned design runs at its tuned gains (``metrics.json`` names the directory and the
    protocol under ``tuned``)."""
    if spec.simulation is None:
        raise DesignerError("the spec has no [simulation] section (docs/spec.md lists its keys)")
    todo = variants(spec, compare_all, tuned)
    if todo[0][1] is not spec:  # the spec's own law at its tuned gains: the caller's build is another design's
        built = None
    n = int(round(spec.simulation.duration / spec.sample_time))
    off = spec.simulation.estimator_off_at
    off = math.inf if off is None else off
    n_ref = {True: len(todo), "main": 1}.get(reference, 0)
    bar = Progress(len(todo) * 2 + n_ref + (1 if python_check else 0) + 1, "simulate") if progress else None
    tick = bar.step if bar else (lambda what: None)

    # everything is written into a private folder and moved into out_dir at the end: a full disk
    # or an interrupt leaves out_dir as it was
    with staged_directory(out_dir, last="metrics.json") as out:
        laws = _prepare(todo, built, checks, out, tick)
        wall, steps, loop_seconds = _run(laws, n, off)
        table, runs = {}, []
        for law in laws:
            table[law.key] = m = _law_metrics(spec, law, n)
            names = {s.name for s in law.loop.model.parts.signals}
            runs.append((law.key, law.loop.columns, law.log, m, "sigma" in names, "w_hat" in names))
            if logs is not None:
                logs[law.key] = (tuple(law.loop.columns), law.log)
            tick(f"metrics {law.key}")
        # the figures are drawn in forked processes while the reference and the cross-check run
        drawing = _draw(spec, runs, laws, figures_on)
        for law in laws[:n_ref]:
            table[law.key]["discretisation"] = _discretisation(spec, law, off)
            tick(f"RK4 reference {law.key}")
        cross = None
        if python_check:
            cross = _python_cross_check(laws[0], off)
            tick("Python loop cross-check")
        files = drawing.write(out) if drawing is not None else []
        experiment = _studies(spec, laws[0], studies)
        tick("figures")
        doc = {
            "laws": table,
            "scenario": _scenario(spec),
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
            "definitions": {**metrics.DEFINITIONS, **metrics.SPLIT_DEFINITIONS},
            "units": metrics.metric_units(spec.units),  # {} without [units]: no unit is guessed
        }
        if tuned is not None:
            doc["tuned"] = {"directory": tuned.directory, "laws": sorted(k for k, _ in todo if tuned.gains(k) is not None),
                            "infeasible": dict(tuned.infeasible), "protocol": tuned.describe()}  # fmt: skip
        if experiment is not None:
            doc.update(experiment)
        # strict JSON: a metric that is not finite (a disturbance undefined after some t) is null,
        # with its reason in the file's null_reasons (docs/contract.md, section 8)
        (out / "metrics.json").write_text(strict_json.dumps(doc) + "\n")
    return doc


def switch_off_metrics(spec, columns, log):
    """The experiment of Figs. 12-13: e1 over the settled part of each phase (m).

    With the estimator: [settle_time, estimator_off_at); without: [estimator_off_at +
    settle_time, end).  RMS and mean, as the paper reports a (mean) error with the estimator off.
    """
    col = {c: i for i, c in enumerate(columns)}
    # the plant's x - x_d: a faulting step reports its own e1 as 0
    t, e1 = log[:, col["t"]], plant_error(log, columns)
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
