"""The work of one task: a batch of runs of one law on its compiled loop.

A task carries everything its runs need as plain numbers (the controller overrides of the grid
point, the world of the draw, the noise seed), so a worker needs only the loop's library --
:class:`~designer.engine.CompiledLoop`, shipped once per worker -- and no sympy at all.
"""

from __future__ import annotations

import math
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
    """Every run of ``task`` in one call of :meth:`~designer.engine.CompiledLoop.run_batch` (each
    run's numbers are those :meth:`~designer.engine.CompiledLoop.run_stats` gives it alone);
    returns ``{"rows": [...], "c_seconds": ...}`` (the seconds spent inside the C loop)."""
    index, params, worlds, seeds = zip(*task.runs)
    metrics, c_seconds = loop.run_batch(task.samples, task.band, params=params, worlds=worlds, seeds=seeds,
                                        ude_off_at=task.ude_off_at, timed=True)  # fmt: skip
    return {"rows": [{"index": i, **m} for i, m in zip(index, metrics)], "c_seconds": c_seconds}
