"""``designer fit`` without a log: the plant's parameters matched to stated summary values.

Where no log exists, ``[fit.targets]`` (:mod:`designer.spec.fit`) states summaries of the
``[simulation]`` scenario -- a publication's or an experiment's -- and the fit runs the scenario
(the spec's duration, reference, ``estimator_off_at`` and ``settle_time``, its sensor noise and
seed: one deterministic run per evaluation, in C) and matches them by the same bounded least
squares as a log (:func:`designer.fit.solve.estimate`), each residual (model - value)/tolerance,
so that the intervals take each tolerance as its statement's standard deviation.  The run is not
a smooth function of the parameters (stick-slip on the rig), so the Jacobian's step is
:data:`DIFF_STEP` and ``--starts`` adds starting points.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine import PLANT_ERROR, Loop
from ..errors import SpecError
from ..spec import Spec
from ..spec.fit import TARGETS
from ..studies.switch_off import fit_sinusoid, reference_frequency
from .replay import inadmissible
from .solve import estimate

__all__ = ["DIFF_STEP", "PENALTY", "match_targets", "measure"]

#: the Jacobian's relative step in z: a run's summaries move in steps at small scales (a slip more
#: or less), so the differences span a few per cent of each parameter
DIFF_STEP = 2e-2
#: the residual of a target the run cannot give (it diverged, or a phase is empty), in tolerances
PENALTY = 1e3


def measure(loop: Loop, spec: Spec, world: dict | None = None) -> dict:
    """Every summary of :data:`designer.spec.fit.TARGETS` of one run of the scenario (None where the
    run cannot give it: it stopped early, the phase is empty, or the plant is not integrable at the
    spec's step, :func:`designer.fit.replay.inadmissible`)."""
    sim = spec.simulation
    if inadmissible(spec, world or {}, spec.sample_time):
        return dict.fromkeys(TARGETS)  # not a plant the solver integrates: no summaries
    n = loop.samples(sim.duration)
    off = sim.estimator_off_at if sim.estimator_off_at is not None else math.inf
    log = loop.run(n, cols=("t", PLANT_ERROR, "xd"), world=world, ude_off_at=off)
    out = dict.fromkeys(TARGETS)
    if len(log) < n or not np.all(np.isfinite(log[:, 1])):
        return out
    t, e1, xd = log[:, 0], log[:, 1], log[:, 2]
    on = (t >= sim.settle_time) & (t < off)
    if on.any():
        out["estimator_on_rms"] = float(np.sqrt(np.mean(e1[on] ** 2)))
    later = t >= off + sim.settle_time
    if later.sum() >= 16:
        fit = fit_sinusoid(t[later], e1[later], reference_frequency(spec, xd, spec.sample_time))
        out.update(estimator_off_mean_error=fit["c0"], estimator_off_amplitude=fit["amplitude"],
                   estimator_off_drift=fit["drift"])  # fmt: skip
    return out


def match_targets(spec: Spec, unknowns: list, threads: int, starts: int, seed: int, loop: Loop | None = None) -> dict:
    """Fit ``unknowns`` (:class:`designer.fit.solve.Unknown`) to ``spec``'s ``[fit.targets]``; the
    estimate with ``targets``: ``{name: {value, tolerance, start, fitted}}``."""
    targets = spec.fit.targets
    if not targets:
        raise SpecError("--data", "give a log, or state [fit.targets] in the spec (docs/fit.md)")
    loop = loop if loop is not None else Loop(spec)
    names = list(targets)

    def summaries(values):
        return measure(loop, spec, world=values)

    def residuals(values):
        got = summaries(values)
        return np.array([PENALTY if got[k] is None else (got[k] - targets[k].value) / targets[k].tolerance
                         for k in names])  # fmt: skip

    first = summaries({u.name: u.start for u in unknowns})
    est = estimate(residuals, unknowns, threads=threads, starts=starts, seed=seed, diff_step=DIFF_STEP, sigma=1.0)
    fitted = summaries(est["values"])
    est["targets"] = {k: {"value": targets[k].value, "tolerance": targets[k].tolerance, "start": first[k],
                          "fitted": fitted[k], "definition": TARGETS[k]} for k in names}  # fmt: skip
    est["residual_rms_start"] = float(np.sqrt(np.mean(residuals({u.name: u.start for u in unknowns}) ** 2)))
    return est
