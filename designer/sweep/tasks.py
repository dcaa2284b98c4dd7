"""The work of one task: a batch of runs of one law on its compiled loop.

A task carries everything its runs need as plain numbers (the controller overrides of the grid
point, the world of the draw, the noise seed), so a worker needs only the loop's library --
:class:`~designer.engine.CompiledLoop`, shipped once per worker -- and no sympy at all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..engine import CompiledLoop

__all__ = ["Task", "run_task"]


@dataclass(frozen=True)
class Task:
    """A batch of runs of one law: ``runs`` are ``(index, params, world, seed)`` tuples."""

    law: str
    runs: tuple
    samples: int
    band: float
    ude_off_at: float = math.inf


def run_task(loop: CompiledLoop, task: Task) -> dict:
    """Every run of ``task`` with :meth:`~designer.engine.CompiledLoop.run_stats`; returns
    ``{"rows": [...], "c_seconds": ...}`` (the seconds spent inside the C loop)."""
    rows, c_seconds = [], 0.0
    for index, params, world, seed in task.runs:
        t0 = time.perf_counter()
        m = loop.run_stats(task.samples, task.band, params=params, world=world, ude_off_at=task.ude_off_at, seed=seed)
        c_seconds += time.perf_counter() - t0
        rows.append({"index": index, **m})
    return {"rows": rows, "c_seconds": c_seconds}
