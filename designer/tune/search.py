"""The search of one law's gains: Optuna's TPE sampler, asked and told in fixed batches.

Each law has its own study, seeded from ``(seed, law)``; its first trial is the law's starting
gains (the spec's own for the spec's law).  Trials are asked :data:`BATCH` at a time -- a number
that does not depend on the workers -- measured in parallel, and told in the order they were
asked, so the sampler sees the same history, and proposes the same points, whatever the number
of workers or the backend: one seed gives bit-identical gains.  The sampler's constraint support
(``Trial.set_constraint``) sees the screen's constraints (:data:`designer.tune.objective.CONSTRAINTS`);
the constant liar spreads the points of one batch.
"""

from __future__ import annotations

import logging
import math
import warnings
import zlib

import numpy as np

from .objective import CONSTRAINTS, PENALTY
from .screen import Candidate
from .space import Space

__all__ = ["BATCH", "STARTUP_TRIALS", "LawSearch"]

#: trials asked (and measured in parallel) at a time: fixed, so the result is the workers'-count's
BATCH = 8
#: trials sampled at random before TPE models the history (the first is the starting gains)
STARTUP_TRIALS = 10


def law_seed(seed: int, law: str) -> int:
    """The sampler seed of ``law``'s study: a function of the tune seed and the law alone."""
    return int(np.random.default_rng([int(seed), zlib.crc32(law.encode("utf-8"))]).integers(2**31 - 1))


class LawSearch:
    """One law's study (module docstring); ``budget`` evaluations, the first the starting gains."""

    def __init__(self, space: Space, budget: int, seed: int):
        import optuna
        from optuna.exceptions import ExperimentalWarning

        optuna.logging.set_verbosity(logging.WARNING)
        self.space, self.budget = space, int(budget)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExperimentalWarning)  # multivariate, constant_liar: stable in use
            sampler = optuna.samplers.TPESampler(seed=law_seed(seed, space.variant), multivariate=True,
                                                 constant_liar=True, n_startup_trials=STARTUP_TRIALS)  # fmt: skip
        self.study = optuna.create_study(direction="minimize", sampler=sampler)
        self.distributions = space.distributions()
        self.study.enqueue_trial(self._inside(space.start_params()))
        self.asked = 0
        self.history: list[dict] = []
        self._open: dict = {}
        self._results: dict = {}

    def _inside(self, params: dict) -> dict:
        """``params`` within the distributions (a start on the edge of a bounded gain's interval)."""
        out = dict(params)
        for name, d in self.distributions.items():
            if hasattr(d, "low"):
                out[name] = min(max(out[name], d.low), d.high)
        return out

    @property
    def remaining(self) -> int:
        return self.budget - self.asked

    def ask(self) -> list[tuple[dict, Candidate]]:
        """The next batch: ``[(gains, candidate)]``; the first trial of all is the starting gains
        exactly (not their clipped image in the search space)."""
        from optuna.exceptions import ExperimentalWarning

        out = []
        for _ in range(min(BATCH, self.remaining)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ExperimentalWarning)
                trial = self.study.ask(self.distributions)
            gains = dict(self.space.start) if trial.number == 0 else self.space.gains(trial.params)
            self._open[trial.number] = (trial, gains)
            out.append((gains, Candidate(self.space.variant, self.space.structure(gains), trial.number,
                                         self.space.runtime(gains))))  # fmt: skip
            self.asked += 1
        return out

    def tell(self, result: dict) -> None:
        """The screen's ``result`` of a trial asked before (in the order asked)."""
        trial, gains = self._open.pop(result["trial"])
        for c in CONSTRAINTS:  # the sampler splits feasible from infeasible trials by these (<= 0: feasible)
            trial.set_constraint(c, min(float(result["constraints"][c]), PENALTY))
        value = result["objective"] if math.isfinite(result["objective"]) else PENALTY
        self.study.tell(trial, value)
        main = result["worlds"][0]
        self.history.append({
            "trial": result["trial"],
            "gains": self.space.searched(gains),
            "objective": result["objective"],
            "feasible": result["feasible"],
            "constraints": dict(result["constraints"]),
            "battery_failures": list(result["battery_failures"]),
            "l2": main["l2"], "l2_transient": main["l2_transient"], "l2_steady": main["l2_steady"],
            "tv_u_per_s": main["tv_u_per_s"], "max_abs_u": main["max_abs_u"],
            "settling_time": main["settling_time"], "saturated_fraction": main["saturated_fraction"],
        })  # fmt: skip
        self._results[result["trial"]] = (gains, result)

    def results(self) -> dict:
        """``{trial: (gains, screen result)}`` of every told trial."""
        return self._results
