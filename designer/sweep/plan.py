"""What a sweep runs: the laws, the gain grid, the Monte Carlo draws, and their split into tasks.

Every run is one closed-loop run of the ``[simulation]`` scenario, numbered: run ``i`` is the
draw ``i % N`` of :meth:`designer.spec.UncertaintySpec.draw` at one grid point of one law.  The
draw depends on (seed, draw index) alone, and the sensor-noise seed of the run too, so the
numbers of a run never depend on the number of workers, the backend or the batching; the same
draw is used at every grid point and for every law (common random numbers: the laws are
compared on the same plants).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError

__all__ = ["GridAxis", "parse_grid", "grid_points", "Run", "plan_runs", "batches", "noise_seed", "MAX_RUNS", "MAX_GRID_POINTS",
           "MAX_GRID_AXES"]  # fmt: skip

#: the most runs one sweep may plan (laws x grid points x draws)
MAX_RUNS = 1_000_000
#: points per grid axis, and axes
MAX_GRID_POINTS = 200
MAX_GRID_AXES = 3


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


def batches(runs, workers: int, per_task_target: int = 8, steps_per_run: int | None = None) -> list[list[Run]]:
    """Runs of one law grouped into tasks: at least ``per_task_target`` tasks per worker and at
    most :data:`TASK_STEPS` steps a task (enough to balance the load, few enough that scheduling,
    a few ms a task, costs nothing against a task's runs); the laws' tasks interleaved, so that no
    law's runs are left for the end."""
    size = max(1, math.ceil(len(runs) / max(1, workers * per_task_target)))
    if steps_per_run:
        size = min(size, max(1, TASK_STEPS // int(steps_per_run)))
    per_law = []
    for law in dict.fromkeys(r.law for r in runs):
        mine = [r for r in runs if r.law == law]
        per_law.append([mine[i : i + size] for i in range(0, len(mine), size)])
    return [b for tier in itertools.zip_longest(*per_law) for b in tier if b is not None]


def noise_seed(seed: int, draw: int) -> int:
    """The sensor-noise seed of draw ``draw`` (non-zero: the generator is xorshift)."""
    return int(np.random.default_rng([int(seed), int(draw), 1]).integers(1, 2**62))
