"""What a sweep runs: the laws, the gain grid, the Monte Carlo draws, and their split into tasks.

Every run is one closed-loop run of the ``[simulation]`` scenario, numbered: run ``i`` is the
draw ``i % N`` of :meth:`designer.spec.UncertaintySpec.draw` at one grid point of one law.  The
draw depends on (seed, draw index) alone, and the sensor-noise seed of the run too, so the
numbers of a run never depend on the number of workers, the backend or the batching; the same
draw is used at every grid point and for every law (common random numbers: the laws are
compared on the same plants).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass

import numpy as np
import psutil  # a dependency of dask.distributed, the sweep's engine

from ..errors import SpecError
from ..laws import LAWS
from ..spec import parse_spec
from ..spec.load import MAX_SEED
from ..spec.source import parse_toml
from ..util.toml_write import dumps as toml_dumps

__all__ = ["GridAxis", "parse_grid", "grid_points", "Run", "plan_runs", "batches", "noise_seed", "MAX_RUNS", "MAX_GRID_POINTS",
           "MAX_GRID_AXES", "MAX_SAMPLES", "MAX_WORKERS", "WORKER_MEMORY", "check_arguments", "check_scheduler",
           "check_grid", "spec_key", "available_memory"]  # fmt: skip

#: the most runs one sweep may plan (laws x grid points x draws); the sweep holds one row of about
#: a kilobyte per run (docs/simulation.md, "Robustness at scale"), so this bounds its memory too
MAX_RUNS = 1_000_000
#: the most Monte Carlo draws (--samples)
MAX_SAMPLES = MAX_RUNS
#: the most local Dask workers (--workers)
MAX_WORKERS = 64
#: the resident memory a local worker process takes, rounded up (measured: about 0.2 GB each, a
#: designer import and the loop's library; docs/simulation.md): --workers W needs W times this free
WORKER_MEMORY = 256 * 2**20
#: points per grid axis, and axes
MAX_GRID_POINTS = 200
MAX_GRID_AXES = 3
#: a Dask scheduler address: ``host:port`` or ``scheme://host:port`` (a name, an IPv4 address or a
#: bracketed IPv6 address), the port 1-65535
_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(?:[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\])"
                      r":(\d{1,5})\Z")  # fmt: skip


def check_scheduler(address: str) -> None:
    """Refuse a ``--scheduler`` that is not a Dask address (``tcp://10.0.0.5:8786``,
    ``host:8786``) before anything is started."""
    m = _ADDRESS.match(str(address))
    if m is None or not 1 <= int(m.group(1)) <= 65535:
        raise SpecError("--scheduler", f"{address!r} is not a scheduler address: write HOST:PORT or "
                                       "tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)")  # fmt: skip


def check_arguments(samples: int, seed: int | None, workers: int | None, scheduler: str | None) -> None:
    """The sweep's arguments, each against its documented range, before any work starts: a
    :class:`~designer.errors.SpecError` keyed by the flag."""
    if samples < 0:
        raise SpecError("--samples", f"must be >= 0, got {samples}")
    if samples > MAX_SAMPLES:
        raise SpecError("--samples", f"must be at most {MAX_SAMPLES}, got {samples}")
    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise SpecError("--seed", f"must be an integer from 0 to 2**62 = {MAX_SEED}, got {seed}")
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise SpecError("--workers", f"must be from 1 to {MAX_WORKERS}, got {workers}")
    if workers is not None and workers > 1:
        free = available_memory()
        if workers * WORKER_MEMORY > free:
            raise SpecError("--workers", f"{workers} local workers need about {workers * WORKER_MEMORY / 2**30:.1f} GiB "
                                         f"({WORKER_MEMORY / 2**20:.0f} MiB each) and this machine has "
                                         f"{free / 2**30:.1f} GiB available: at most "
                                         f"{max(1, int(free // WORKER_MEMORY))}")  # fmt: skip
    if scheduler is not None:
        check_scheduler(scheduler)


def available_memory() -> int:
    """Bytes of memory available to new processes now (``MemAvailable``: free plus reclaimable)."""
    return int(psutil.virtual_memory().available)


def spec_key(spec, name: str) -> str | None:
    """The dotted spec key the run-time parameter ``name`` of the spec's controller comes from
    (None: it has none, e.g. Ts, which --grid refuses)."""
    law = LAWS[spec.law]
    if name in law.gain_names:
        return ".".join(law.key_path(name))
    if spec.law == "custom" and name in spec.gains:
        return ".".join((*law.gain_tables[0], name))
    if name in ("u_min", "u_max") and spec.actuator is not None:
        return f"actuator.{name}"
    if name in ("state_max", "input_max"):
        return f"limits.{name}"
    if name.startswith("dif_") and spec.differentiator is not None and name[4:] in spec.differentiator.values:
        return f"differentiator.{name[4:]}"
    if name in spec.plant.params:
        return f"plant.params.{name}"
    return None


def _critical(values) -> list[float]:
    """An axis's values where a constraint of the spec on one key -- an interval, or 0 or a
    magnitude range -- is broken first if anywhere: its ends and the value nearest 0."""
    vals = sorted(set(values))
    out = {vals[0], vals[-1], min(vals, key=abs)}
    return sorted(out)


def check_grid(spec, axes) -> None:
    """Every grid point the spec would refuse is refused before any run: each is written into the
    spec's own document and read back through the spec reader (:func:`designer.spec.parse_spec`).

    Read at the corners of the grid over each axis's :func:`_critical` values (at most 27
    readings): the spec's constraints on one key are intervals (or 0 and a magnitude range), and
    those between keys (u_min < u_max) are orderings -- each is broken at one of those points if
    at any point of the grid."""
    if not axes:
        return
    keys = {}
    for ax in axes:
        key = spec_key(spec, ax.name)
        if key is None:
            raise SpecError("--grid", f"{ax.name!r} has no key in the spec to check its values against")
        keys[ax.name] = key
    doc = parse_toml(spec.source)
    for point in itertools.product(*[[(ax.name, v) for v in _critical(ax.values)] for ax in axes]):
        trial = _with(doc, {keys[n]: v for n, v in point})
        try:
            parse_spec(toml_dumps(trial).encode("utf-8"), origin=spec.origin)
        except SpecError as exc:
            first = getattr(exc, "errors", [exc])[0]
            shown = ", ".join(f"{n}={v:g}" for n, v in point)
            raise SpecError("--grid", f"the grid point {shown} is a spec the reader refuses ({first.key}: "
                                      f"{first.message})") from None  # fmt: skip


def _with(doc: dict, values: dict) -> dict:
    """A copy of the TOML document ``doc`` with the dotted keys of ``values`` set."""
    out = copy.deepcopy(doc)
    for dotted, v in values.items():
        *path, last = dotted.split(".")
        d = out
        for part in path:
            d = d.setdefault(part, {})
        d[last] = float(v)
    return out


@dataclass(frozen=True)
class GridAxis:
    """One ``--grid NAME=LO:HI:POINTS`` axis: a run-time parameter of the spec's law, linearly spaced."""

    name: str
    values: tuple


def parse_grid(items, params) -> list[GridAxis]:
    """The ``--grid`` axes; ``params`` are the run-time parameters of the law (name -> default).
    A bad item is a :class:`~designer.errors.SpecError` keyed ``--grid``."""
    axes = []
    for item in items or ():
        name, sep, rng = str(item).partition("=")
        parts = rng.split(":")
        if not sep or len(parts) != 3:
            raise SpecError("--grid", f"{item!r}: write NAME=LO:HI:POINTS, e.g. rho=10:200:20")
        if name not in params:
            known = ", ".join(n for n in params if n not in ("Ts",)) or "none"
            raise SpecError("--grid", f"{name!r} is not a run-time parameter of the law (one of {known}); structural "
                            "settings (p, q, the filter order) need a spec each")  # fmt: skip
        if name == "Ts":
            raise SpecError("--grid", "Ts is the sample time of the whole loop, not a gain: give a spec per Ts")
        if any(a.name == name for a in axes):
            raise SpecError("--grid", f"{name!r} is given twice")
        try:
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise SpecError("--grid", f"{item!r}: LO and HI must be numbers and POINTS an integer") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or not 1 <= n <= MAX_GRID_POINTS:
            raise SpecError("--grid", f"{item!r}: finite bounds and 1..{MAX_GRID_POINTS} points")
        if n > 1 and not hi > lo:
            raise SpecError("--grid", f"{item!r}: HI must be greater than LO")
        axes.append(GridAxis(name, tuple(float(v) for v in np.linspace(lo, hi, n))))
    if len(axes) > MAX_GRID_AXES:
        raise SpecError("--grid", f"at most {MAX_GRID_AXES} axes")
    return axes


def grid_points(axes) -> list[dict]:
    """Every point of the crossed axes (``[{}]`` without a grid)."""
    points = [{}]
    for ax in axes:
        points = [dict(p, **{ax.name: v}) for p in points for v in ax.values]
    return points


@dataclass(frozen=True)
class Run:
    """One planned run: its index, the law (variant key), the grid point, the draw index."""

    index: int
    law: str
    point: int
    draw: int


def plan_runs(points_per_law: dict, n_draws: int) -> list[Run]:
    """Law by law, point by point, draw by draw (``points_per_law``: law -> number of grid
    points); at least one draw (the nominal world) per point."""
    n_draws = max(1, n_draws)
    total = sum(points_per_law.values()) * n_draws
    if total > MAX_RUNS:
        raise SpecError("--samples", f"{total} runs planned (laws x grid points x samples); the limit is {MAX_RUNS}")
    runs, i = [], 0
    for law, n_points in points_per_law.items():
        for p in range(n_points):
            for d in range(n_draws):
                runs.append(Run(i, law, p, d))
                i += 1
    return runs


#: at most this many loop steps per task (about 1-2 s of C): the last tasks to finish leave the
#: other workers idle for no longer than that, whatever the number of runs
TASK_STEPS = 20_000_000


def batches(runs, workers: int, per_task_target: int = 8, steps_per_run: int | None = None,
            lanes: int = 1) -> list[list[Run]]:  # fmt: skip
    """Runs of one law grouped into tasks: at least ``per_task_target`` tasks per worker and at
    most :data:`TASK_STEPS` steps a task (enough to balance the load, few enough that scheduling,
    a few ms a task, costs nothing against a task's runs), rounded up to a multiple of ``lanes``
    (a task is one call of the batch entry, whose blocks of ``lanes`` runs cost the same full or
    not); the laws' tasks interleaved, so that no law's runs are left for the end."""
    size = max(1, math.ceil(len(runs) / max(1, workers * per_task_target)))
    if steps_per_run:
        size = min(size, max(1, TASK_STEPS // int(steps_per_run)))
    size = max(1, int(lanes)) * math.ceil(size / max(1, int(lanes)))
    per_law = []
    for law in dict.fromkeys(r.law for r in runs):
        mine = [r for r in runs if r.law == law]
        per_law.append([mine[i : i + size] for i in range(0, len(mine), size)])
    return [b for tier in itertools.zip_longest(*per_law) for b in tier if b is not None]


def noise_seed(seed: int, draw: int) -> int:
    """The sensor-noise seed of draw ``draw`` (non-zero: the generator is xorshift)."""
    return int(np.random.default_rng([int(seed), int(draw), 1]).integers(1, 2**62))
