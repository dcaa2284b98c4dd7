"""``designer sweep``: Monte Carlo over the plant uncertainty and gain grids, on Dask.

Each run is the ``[simulation]`` scenario (its reference, disturbance and duration; the estimator
on throughout) with the generated controller (nominal gains, or a
point of ``--grid``) against a plant drawn from ``[uncertainty]``
(:class:`designer.spec.UncertaintySpec`), run in C by the loop's ``run_stats`` entry -- the
metrics of ``designer simulate`` computed at the full sample rate without a log.  One library
per law (the structure), compiled once and shipped once per worker; the runs' numbers travel in
tasks of many runs (:mod:`.plan`, :mod:`.tasks`, :mod:`.backends`).  Same spec and seed, same
numbers, whatever the workers or the backend.
"""

from __future__ import annotations

import csv
import io
import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..engine import LANES, PLANT_ERROR, Loop
from ..errors import SpecError
from ..laws import style
from ..sim import variants
from ..sim.metrics import settling_band
from ..spec import Spec
from ..util import strict_json
from ..util.figures import start_render
from ..util.files import write_files
from ..util.numbers import number
from ..util.progress import Progress
from . import figures, sensitivity, summary
from .backends import default_workers, execute
from .plan import GridAxis, batches, check_arguments, check_grid, grid_points, noise_seed, parse_grid, plan_runs
from .tasks import Task

__all__ = ["sweep", "GridAxis", "parse_grid", "write_sweep", "format_sweep", "public", "TABLE_COLUMNS"]

#: the per-run table's metric columns (after index, law, point, draw and the drawn/grid values)
TABLE_COLUMNS = ("stable", "bounded", "finite", "fault_samples", "l2", "energy", "max_abs_u", "tv_u_per_s",
                 "settling_time", "max_abs_e1", "max_abs_w_error", "samples")  # fmt: skip


def sweep(spec: Spec, samples: int, seed: int | None = None, compare_all: bool = False, grid=(),
          workers: int | None = None, scheduler: str | None = None, progress: bool = True,
          cluster: bool | None = None, sensitivity_method: str | None = None) -> dict:
    """Plan, run and sum up a sweep; returns the document ``--json`` prints (with ``"rows"``,
    the per-run table, and ``"figures"`` jobs, which :func:`write_sweep` turns into files).

    Parameters
    ----------
    spec : designer.spec.Spec
        With ``[simulation]``; with ``[uncertainty]`` when ``samples > 0``.
    samples : int
        Monte Carlo draws (0: the nominal world, for a grid alone).
    seed : int, optional
        Of the draws; default ``[simulation] seed``.
    compare_all : bool
        Every law of the comparison, each on the same draws (the grid is the spec's law's).
    grid : sequence of str
        ``NAME=LO:HI:POINTS`` items over run-time parameters of the spec's law.
    workers, scheduler, cluster
        See :func:`designer.sweep.backends.execute`.
    sensitivity_method : {"sobol", "morris"}, optional
        Instead of Monte Carlo draws, the design of :mod:`designer.sweep.sensitivity` over the
        ``[uncertainty]`` entries and the grid axes (``samples``: Saltelli's base sample or the
        Morris trajectories); the document adds ``sensitivity`` and ``sensitivity_design``.
    """
    if spec.simulation is None:
        raise SpecError("simulation", "a sweep runs the [simulation] scenario; the spec has none")
    if samples < 0:
        raise SpecError("--samples", f"must be >= 0, got {samples}")
    if samples > 0 and not spec.uncertainty.entries and sensitivity_method is None:
        raise SpecError("uncertainty", "--samples draws from the [uncertainty] table; the spec has none")
    check_arguments(samples, seed, workers, scheduler)
    seed = int(spec.simulation.seed if seed is None else seed)
    todo = variants(spec, compare_all)
    loops = [Loop(s, compile=False) for _, s in todo]
    main_key, main = todo[0][0], loops[0]
    # every argument and grid point is checked before anything is compiled or started
    axes = parse_grid(grid, main.param_defaults)
    check_grid(spec, axes)
    design, points, runs = _plan(spec, todo, main_key, axes, samples, seed, compare_all, sensitivity_method)
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compilers run in parallel
        list(pool.map(Loop.compile, loops))
    n = main.samples(spec.simulation.duration)
    # the estimator stays on: the sweep asks how the design fares on other plants, and the
    # estimator_off_at experiment of [simulation] is designer simulate's
    off = math.inf
    nominal = main.run(n, cols=(PLANT_ERROR, "xd"), ude_off_at=off)
    band = settling_band(spec, nominal[:, 0], nominal[:, 1])
    draws, worlds, seeds = _draws(spec, samples, seed, main.seed, design)
    tasks = _tasks(runs, points, worlds, seeds, n, band, off, (workers, scheduler, cluster))
    bar = Progress(len(runs), "sweep") if progress else None
    portable = {key: lp.portable() for (key, _), lp in zip(todo, loops)}
    per_step = _yardstick(portable, n, band, off)  # before any worker starts: nothing else runs
    results, info = execute(portable, tasks, workers, scheduler, bar, cluster)
    rows = _rows(runs, results)
    laws = {key: summary.summarise([row for row in rows if row["law"] == key], draws, points) for key, _ in todo}
    doc = {
        "name": spec.name,
        "samples": samples,
        "seed": seed,
        "uncertainty": {e.name: {"nominal": e.nominal, "law": e.law.describe(), "sets": e.world}
                        for e in spec.uncertainty.entries},  # fmt: skip
        "grid_axes": {a.name: list(a.values) for a in axes},
        "settling_band": band,
        "laws": laws,
        "grid": [] if design else _grid_summaries(rows, axes, points, draws, main_key),
        "engine": _engine_doc(rows, len(tasks), info, per_step),
        "definitions": summary.DEFINITIONS,
    }
    doc["rows"] = rows
    doc["draws"] = draws
    doc["points"] = points
    doc["_axes"] = [] if design else axes  # a sensitivity design is no grid to draw
    if design:
        doc.update(sensitivity.analyse(design, rows))
    return doc


def _plan(spec, todo, main_key, axes, samples: int, seed: int, compare_all: bool, method):
    """``(design, points, runs)``: the sensitivity design (None for Monte Carlo), the grid points
    and the planned runs."""
    if method is not None:
        design = sensitivity.design(spec, axes, method, samples, seed, compare_all)
        return design, design.points, design.runs(main_key)
    points = grid_points(axes)
    return None, points, plan_runs({key: (len(points) if key == main_key else 1) for key, _ in todo}, samples)


def _draws(spec, samples: int, seed: int, nominal_seed: int, design=None):
    """``(draws, worlds, seeds)``: each Monte Carlo draw's values, the world overrides they set and
    its sensor-noise seed -- one nominal draw without samples; with a sensitivity ``design`` its
    draws, every run its own, all on the scenario's noise (the metrics a function of the factors)."""
    if design:
        return design.draws, [spec.uncertainty.world(d) for d in design.draws], [nominal_seed] * len(design.draws)
    if samples <= 0:
        return [{}], [spec.uncertainty.world({})], [nominal_seed]
    draws = [spec.uncertainty.draw(seed, d) for d in range(samples)]
    return draws, [spec.uncertainty.world(d) for d in draws], [noise_seed(seed, d) for d in range(samples)]


def _tasks(runs, points, worlds, seeds, n: int, band: float, off: float, where) -> list[Task]:
    """The runs as tasks for the workers of ``where`` (``(workers, scheduler, cluster)``, as
    :func:`~.backends.execute` takes them), each run's numbers with it (:func:`.plan.batches`: whole
    blocks of the batch entry's lanes)."""
    workers, scheduler, cluster = where
    in_process = scheduler is None and workers == 1 and not cluster
    n_workers = 1 if in_process else (workers or default_workers())
    return [Task(b[0].law, tuple((r.index, points[r.point], worlds[r.draw], seeds[r.draw]) for r in b), n, band, off)
            for b in batches(runs, n_workers, steps_per_run=n, lanes=LANES)]  # fmt: skip


def _best_seconds(run, repeats: int = 3) -> float:
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best


def _yardstick(loops: dict, n: int, band: float, off: float) -> dict:
    """The yardsticks of the throughput: law -> seconds per closed-loop step on one core here, of
    the single-run loop (``"single"``, the best of three runs) and of the batch entry (``"batched"``,
    one call of :data:`~designer.engine.LANES` nominal runs, the best of two) -- weighted below by
    each law's share of the runs, since the laws' steps differ in cost."""
    out = {}
    for key, lp in loops.items():
        single = _best_seconds(lambda lp=lp: lp.run_stats(n, band, ude_off_at=off)) / n
        batched = _best_seconds(lambda lp=lp: lp.run_batch(n, band, worlds=[{}] * LANES, ude_off_at=off), 2)
        out[key] = {"single": single, "batched": batched / (n * LANES)}
    return out


def _rows(runs, results) -> list[dict]:
    """The per-run table in plan order: each run's metrics, law, grid point, draw and verdicts."""
    by_index = {row["index"]: row for res in results for row in res["rows"]}
    rows = []
    for r in runs:
        row = dict(by_index[r.index], law=r.law, point=r.point, draw=r.draw)
        row["stable"], row["bounded"] = summary.stable(row), summary.bounded(row)
        rows.append(row)
    return rows


def _grid_summaries(rows, axes, points, draws, main_key) -> list[dict]:
    """Per grid point, the summary of the spec's law's runs there (none without a grid)."""
    if not axes:
        return []
    return [{"point": p, "laws": {main_key: summary.summarise([row for row in rows if row["law"] == main_key
                                                                and row["point"] == j], draws, points)}}
            for j, p in enumerate(points)]  # fmt: skip


def _engine_doc(rows, n_tasks: int, info: dict, per_step: dict) -> dict:
    """The ``engine`` entry: where and how fast the runs went, against the one-core yardsticks."""
    steps = sum(row["samples"] for row in rows)
    rates = {}
    for kind in ("single", "batched"):
        serial = sum(per_step[row["law"]][kind] * row["samples"] for row in rows)
        rates[kind] = steps / serial if serial > 0 else None
    seconds, n_workers = info["seconds"], info["workers"]
    rate = steps / seconds if seconds > 0 else None
    return {
        "backend": info["backend"], "workers": n_workers, "runs": len(rows), "tasks": n_tasks, "steps": steps,
        "seconds": seconds, "startup_seconds": info["startup_seconds"], "steps_per_s": rate,
        "single_run_steps_per_s": rates["single"], "batched_steps_per_s": rates["batched"],
        "efficiency": rate / (rates["batched"] * n_workers) if rate and rates["batched"] else None,
        "outside_c_fraction": 1.0 - info["c_seconds"] / (seconds * n_workers) if seconds > 0 else None,
    }  # fmt: skip


def _table(doc) -> tuple[list[str], list[list]]:
    names = sorted({k for d in doc["draws"] for k in d})
    gnames = list(doc["grid_axes"])
    head = ["index", "law", "point", "draw", *names, *gnames, *TABLE_COLUMNS]
    body = []
    for row in doc["rows"]:
        d, p = doc["draws"][row["draw"]], doc["points"][row["point"]]
        body.append([row["index"], row["law"], row["point"], row["draw"], *[d.get(k) for k in names],
                     *[p.get(k) for k in gnames], *[row[k] for k in TABLE_COLUMNS]])  # fmt: skip
    return head, body


def _table_file(doc, table="parquet") -> tuple[str, bytes]:
    """``sweep.parquet`` when pyarrow is installed and ``table`` is "parquet", else ``sweep.csv``."""
    head, body = _table(doc)
    try:
        if table != "parquet":
            raise ImportError
        import pyarrow as pa  # optional: the CSV is the fallback
        import pyarrow.parquet as pq
    except ImportError:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(head)
        w.writerows(body)
        return "sweep.csv", buf.getvalue().encode("utf-8")
    table = pa.table({h: [r[i] for r in body] for i, h in enumerate(head)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return "sweep.parquet", sink.getvalue().to_pybytes()


def public(doc) -> dict:
    """The document without the per-run table and the plan (what ``--json`` prints)."""
    return {k: v for k, v in doc.items() if k not in ("rows", "draws", "points", "_axes")}


def write_sweep(doc, out_dir, table="parquet") -> Path:
    """``sweep.json``, the per-run table and the figures into ``out_dir`` (all or nothing).

    ``table``: "parquet" (``sweep.parquet`` when pyarrow is installed, else ``sweep.csv``) or
    "csv" (a small table: pyarrow's import, which pulls in pandas, costs more than the table)."""
    if table not in ("parquet", "csv"):
        raise ValueError(f"table must be 'parquet' or 'csv', got {table!r}")
    rows_by_law = {law: [r for r in doc["rows"] if r["law"] == law] for law in doc["laws"]}
    main = next(iter(doc["laws"]))
    jobs = figures.figure_jobs(rows_by_law, doc["_axes"], doc["grid"], main) + sensitivity.figure_jobs(doc)
    pngs = start_render([(build, ()) for _, build in jobs]).result()
    files = {name: data for (name, _), data in zip(jobs, pngs)}
    tname, tdata = _table_file(doc, table)
    files[tname] = tdata
    pub = dict(public(doc), figures=sorted(n for n in files if n.endswith(".png")), table=tname)
    files["sweep.json"] = strict_json.dumps(pub) + "\n"
    return write_files(files, out_dir, last="sweep.json")


def _f(x, spec=".3g"):
    return number(x, spec)


def format_sweep(doc) -> str:
    """The summary table ``designer sweep`` prints."""
    eng = doc["engine"]
    lines = [f"{doc['name']}: {eng['runs']} runs ({doc['samples']} draws, seed {doc['seed']}), settling band "
             f"{doc['settling_band']:.3g}",
             f"  {'law':<24} {'stable':>7} {'bounded':>8} {'l2 p50':>9} {'l2 p95':>9} {'l2 max':>9} "
             f"{'max|u| p95':>11} {'TV(u)/s p95':>12}"]  # fmt: skip
    for key, s in doc["laws"].items():
        lines.append(f"  {style(key)[0]:<24} {_f(s['stable_fraction'], '.1%'):>7} {_f(s['bounded_fraction'], '.1%'):>8} "
                     f"{_f(s['l2']['p50']):>9} {_f(s['l2']['p95']):>9} {_f(s['l2']['max']):>9} "
                     f"{_f(s['max_abs_u']['p95']):>11} {_f(s['tv_u_per_s']['p95']):>12}")  # fmt: skip
    for key, s in doc["laws"].items():
        w = s.get("worst")
        if w:
            params = ", ".join(f"{k} = {v:.4g}" for k, v in {**w["params"], **w["grid"]}.items()) or "nominal"
            lines.append(f"  worst {style(key)[0]}: run {w['run']} ({params}): l2 {_f(w['l2'])}"
                         f"{'' if w['stable'] else ' -- not stable'}")  # fmt: skip
    lines.append(f"engine: {eng['backend']}, {eng['workers']} worker(s), {eng['tasks']} tasks, {eng['steps']:.3g} steps "
                 f"in {eng['seconds']:.2f} s = {_f(eng['steps_per_s'])} steps/s ({_f(eng['efficiency'], '.0%')} of "
                 f"{eng['workers']} x the single-run {_f(eng['single_run_steps_per_s'])} steps/s)")  # fmt: skip
    lines += sensitivity.format_lines(doc)
    return "\n".join(lines)
