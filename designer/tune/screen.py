"""The screen every candidate of ``designer tune`` passes through: cheap, on the workers.

A candidate is one law's run-time gains on one compiled structure.  The screen runs, in C:

* the ``[simulation]`` scenario in each search world (the scenario's own world and the
  ``[uncertainty]`` search draws, each with its own noise seed), logging e1 (the plant's
  x - x_d), u and u before saturation: the metrics of :mod:`designer.sim.metrics`, split at
  ``transient_end``, and the objective of :mod:`.objective`;
* a short battery on the nominal world (:class:`designer.measured.Battery`'s own loop and
  worlds): regulation from every ``[check]`` initial error, w = 0, for at most
  :data:`BATTERY_SECONDS`, with the actuator limits and at check (m)'s margin points; each run classified by :func:`designer.measured.classify.classify` and judged by the
  battery's own rule (:meth:`designer.measured.Battery.verdict`).

Everything a worker needs travels as plain numbers (:class:`Screen`, :class:`Candidate`); the
loops are shipped once per worker.  The verdict of the screen is a screen's: the design the tool
returns has also passed the full ``designer check``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..engine import PLANT_ERROR
from ..measured import Battery
from ..measured.battery import CONFIRM_FACTOR
from ..measured.classify import classify
from ..sim.metrics import compute, tracking_split
from .objective import CONSTRAINTS, PENALTY, Objective

__all__ = ["ABORT_FACTOR", "BATTERY_SECONDS", "BatteryCase", "Candidate", "Screen", "World", "evaluate"]

#: the longest run of the screen's battery, s (the full check runs [check] duration)
BATTERY_SECONDS = 3.0
#: a scenario run stops once |e1| exceeds this many times the error scale E (it has failed)
ABORT_FACTOR = 1e3
_COLUMNS = ("t", "x", "xd", "u", "u_raw", "fault")


@dataclass(frozen=True)
class World:
    """One world of the scenario: a label, the loop's world overrides and the noise seed."""

    label: str
    world: dict
    seed: int


@dataclass(frozen=True)
class BatteryCase:
    """One run of the short battery: its label, world, parameter overrides, |e(0)| and tolerance."""

    label: str
    world: dict
    params: dict
    e0n: float
    tolerance: float


@dataclass(frozen=True)
class Screen:
    """What every candidate of one law is measured on (plain numbers)."""

    samples: int
    sample_time: float
    transient_end: float
    band: float
    abort_e1: float
    worlds: tuple
    battery: tuple
    battery_samples: int
    cycle_accept: float | None
    objective: Objective
    saturates: bool
    max_saturated_fraction: float
    #: the largest max |w - w_hat| / max |w| over the scenario's second half (check (est)'s figure):
    #: [requirements] max_estimation_error_ratio, else 1 (an estimate no better than w_hat = 0)
    estimation_limit: float = 1.0


@dataclass(frozen=True)
class Candidate:
    """One point of one law's search: the trial number and the run-time parameters."""

    law: str
    structure: str
    trial: int
    params: dict


class _Judge:
    """The battery's verdict rule without a battery (a worker has only the compiled loop)."""

    verdict = Battery.verdict

    def __init__(self, cycle_accept):
        self.cycle_accept = cycle_accept


def completed_rows(log, n: int) -> bool:
    """The log holds every one of the ``n`` samples asked for, all finite."""
    return len(log) == n and bool(np.all(np.isfinite(log)))


def world_metrics(loop, screen: Screen, params: dict, w: World) -> dict:
    """The scenario in world ``w`` at ``params``: :func:`~designer.sim.metrics.compute`'s metrics
    and :func:`~designer.sim.metrics.tracking_split`'s, with ``completed`` and ``c_seconds``."""
    n, ts = screen.samples, screen.sample_time
    world = dict(w.world, abort_e1=screen.abort_e1)
    estimates = "w_hat" in loop.col
    cols = _COLUMNS + (("w", "w_hat") if estimates else ())
    log, dt = loop.run(n, cols=cols, params=params, world=world, seed=w.seed, timed=True)
    if len(log) == 0:
        log = np.zeros((1, len(cols)))
        log[0, 2] = math.inf  # no sample at all: nothing finite to measure
    finite = np.all(np.isfinite(log), axis=1)
    if not finite.all():  # measure up to the first non-finite row: the loop stopped there
        log = log[: max(1, int(np.argmin(finite)))]
    m = compute(log[:, : len(_COLUMNS)], _COLUMNS, ts, screen.band, False)
    m["estimation_ratio"] = None
    if estimates:  # as check (est) measures it in the scenario: over the second half of the run
        half = log[n // 2 :] if completed_rows(log, n) else log[:0]
        w_max = float(np.max(np.abs(half[:, -2]))) if len(half) else 0.0
        err = float(np.max(np.abs(half[:, -2] - half[:, -1]))) if len(half) else math.inf
        m["estimation_ratio"] = err / w_max if w_max > 0 else (0.0 if err == 0.0 else math.inf)
    e1 = log[:, 1] - log[:, 2]
    completed = len(log) == n and bool(np.all(np.isfinite(e1)))
    if not completed:
        # the samples the loop did not run count at the abort bound: l2 stays finite and larger
        # than any run that held -- a diverging candidate ranks below every bounded one
        e1 = np.concatenate([np.nan_to_num(e1, nan=screen.abort_e1, posinf=screen.abort_e1,
                                           neginf=-screen.abort_e1), np.full(n - len(e1), screen.abort_e1)])
        m["settling_time"] = None
    m.update(tracking_split(e1, ts, screen.transient_end, n, log[:, 3], log[:, 4]))
    for k in ("max_abs_u", "tv_u_per_s", "energy"):
        if not math.isfinite(m[k]):
            m[k] = PENALTY
    m["completed"], m["c_seconds"] = completed, dt
    return m


def _classified(loop, screen: Screen, case: BatteryCase, params: dict, n: int):
    """``(run, C seconds)``: ``case`` for ``n`` samples, classified."""
    t0 = time.perf_counter()
    log = loop.run(n, cols=(PLANT_ERROR, "fault"), params={**params, **case.params}, world=case.world)
    dt = time.perf_counter() - t0
    run = classify(log[:, 0], screen.sample_time, case.e0n, case.tolerance, n * screen.sample_time, case.label,
                   samples=n, faults=int(np.count_nonzero(log[:, 1])))  # fmt: skip
    return run, dt


def battery_failures(loop, screen: Screen, params: dict) -> tuple[list, float]:
    """``(labels of the failing runs, C seconds)`` of the short battery at ``params``.

    A run the battery's rule fails (short of diverging) is run again :data:`CONFIRM_FACTOR`
    times as long before it counts, as the battery does: a lightly damped loop's windows can
    look like growth over a few seconds.  The longer run holds when its error has halved or when
    the rule accepts it."""
    judge = _Judge(screen.cycle_accept)
    failed, c_seconds = [], 0.0
    n = screen.battery_samples
    for case in screen.battery:
        run, dt = _classified(loop, screen, case, params, n)
        c_seconds += dt
        if judge.verdict(run) != "fails":
            continue
        if run.kind not in ("diverges", "faults"):
            longer, dt = _classified(loop, screen, case, params, n * CONFIRM_FACTOR)
            c_seconds += dt
            if judge.verdict(longer) != "fails" or (longer.kind not in ("diverges", "faults")
                                                    and longer.amplitude <= 0.5 * run.amplitude):  # fmt: skip
                continue
            run = longer
        failed.append(f"{case.label}: {run.kind}")
    return failed, c_seconds


def _estimation(worlds, limit: float) -> float:
    """The ``estimation`` constraint: the worst world's ratio less the limit (-1: no estimate)."""
    ratios = [m["estimation_ratio"] for m in worlds if m["estimation_ratio"] is not None]
    if not ratios:
        return -1.0
    worst = max(ratios) - limit
    return min(worst, PENALTY) if math.isfinite(worst) else PENALTY


def evaluate(scenario_loop, battery_loop, screen: Screen, candidate: Candidate) -> dict:
    """The screen of ``candidate`` (module docstring): the objective (mean of J over the worlds),
    the constraints of :data:`~designer.tune.objective.CONSTRAINTS`, the metrics of each world
    (the first is the scenario's own) and the C seconds."""
    t0 = time.perf_counter()
    params = dict(candidate.params)
    worlds = [world_metrics(scenario_loop, screen, params, w) for w in screen.worlds]
    c_seconds = sum(m.pop("c_seconds") for m in worlds)
    failed, cb = battery_failures(battery_loop, screen, params) if screen.battery else ([], 0.0)
    c_seconds += cb
    objective = float(np.mean([screen.objective.value(m) for m in worlds]))
    band = max(m["max_abs_e1_steady"] for m in worlds) / screen.band - 1.0
    constraints = {
        "finite": sum(not m["completed"] for m in worlds) - 0.5,
        "band": min(band, PENALTY) if math.isfinite(band) else PENALTY,
        "actuator": (max(m["saturated_fraction"] for m in worlds) - screen.max_saturated_fraction
                     if screen.saturates else -1.0),
        "battery": len(failed) - 0.5,
        "estimation": _estimation(worlds, screen.estimation_limit),
    }
    assert tuple(constraints) == CONSTRAINTS
    return {
        "law": candidate.law,
        "trial": candidate.trial,
        "objective": objective,
        "constraints": constraints,
        "feasible": all(v <= 0.0 for v in constraints.values()),
        "battery_failures": failed,
        "worlds": [{k: m[k] for k in _KEPT} for m in worlds],
        "c_seconds": c_seconds,
        "seconds": time.perf_counter() - t0,
    }


#: the metrics of each world a candidate's result keeps
_KEPT = ("l2", "l2_transient", "l2_steady", "max_abs_e1_steady", "tv_u_per_s", "max_abs_u", "energy", "settling_time",
         "saturated_fraction", "fault_samples", "completed", "estimation_ratio")  # fmt: skip
