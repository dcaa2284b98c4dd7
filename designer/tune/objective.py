"""What ``designer tune`` minimises and which verdicts a candidate must pass.

The objective is one weighted sum for every law alike (the weights of ``[tune.weights]``,
:data:`designer.spec.tune.DEFAULT_WEIGHTS`), each term a metric of the ``[simulation]`` scenario
(:mod:`designer.sim.metrics`) over a scale of the spec, so that the terms are numbers of order one
and the same for every law::

    J = w_l2_transient * l2_transient / E   + w_l2_steady * l2_steady / band
      + w_tv_u * TV(u)/s / U                + w_max_u * max|u| / U
      + w_settling_time * t_settle / T_f    + w_energy * integral(u^2 dt) / (U^2 T_f)

``E`` is the scenario's initial error |x0 - x_d(0)| (at least the band), ``band`` the settling
band, ``T_f`` the run's length and ``U`` the actuator's larger limit magnitude (without
``[actuator]``: the spec's own design's max |u| in the scenario).  A run that never settles
counts ``t_settle = T_f``.  A candidate is measured on several worlds (the scenario's and
``[tune] search_draws`` draws of ``[uncertainty]``); its objective is the mean of J over them.

The constraints (each feasible when <= 0, Optuna's convention) are the tool's own verdicts:

``finite``
    every run of the screen finished (none stopped on a non-finite state or past the abort bound);
``band``
    the settling band held after ``transient_end`` in every world: max |e1| / band - 1;
``actuator``
    with ``[actuator]``: the share of the run spent at a limit, less ``[tune]
    max_saturated_fraction``, in every world;
``battery``
    the screen's short battery (regulation from each ``[check]`` initial error, w = 0, with the
    actuator limits and at the margin points of check (m)) holds: the runs that fail;
``estimation``
    for a law with an estimate: max |w - w_hat| / max |w| over the second half of the scenario, in
    every world, below ``[requirements] max_estimation_error_ratio`` (default 1: an estimate no
    better than w_hat = 0) -- check (est)'s scenario figure;
``check``
    (the result only) ``designer check`` on the spec with the gains written back finds no error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CONSTRAINTS", "DEFINITION", "PENALTY", "Objective"]

#: the constraint names, in the order Optuna receives them
CONSTRAINTS = ("finite", "band", "actuator", "battery", "estimation")
#: the largest constraint value handed to the sampler (an unbounded violation is this)
PENALTY = 1e6
DEFINITION = ("J = sum of weight * term over the [tune.weights]: l2_transient / E, l2_steady / band, TV(u)/s / U, "
              "max|u| / U, settling_time / T_f (T_f when it never settles), energy / (U^2 T_f); E = |e1(0)| of "
              "the scenario (at least the band), U = the actuator's larger limit (else the spec's own design's "
              "max|u|); the mean over the search worlds (the scenario and the [uncertainty] search draws)")


@dataclass(frozen=True)
class Objective:
    """The objective's weights and scales (module docstring); plain numbers, shipped to workers."""

    weights: dict
    error_scale: float
    band: float
    command_scale: float
    duration: float

    def terms(self, m: dict) -> dict:
        """The weighted sum's terms (before weighting) of one world's metrics ``m``."""
        settle = m.get("settling_time")
        u = self.command_scale
        return {
            "l2_transient": m["l2_transient"] / self.error_scale,
            "l2_steady": m["l2_steady"] / self.band,
            "tv_u": m["tv_u_per_s"] / u,
            "max_u": m["max_abs_u"] / u,
            "settling_time": (self.duration if settle is None else settle) / self.duration,
            "energy": m["energy"] / (u * u * self.duration),
        }

    def value(self, m: dict) -> float:
        """J of one world's metrics (finite: a term that is not is :data:`PENALTY`)."""
        total = 0.0
        for name, term in self.terms(m).items():
            w = self.weights.get(name, 0.0)
            if w:
                total += w * (term if math.isfinite(term) else PENALTY)
        return total

    def as_dict(self) -> dict:
        """The weights and scales, as tune.json states them."""
        return {"weights": dict(self.weights), "scales": {"E": self.error_scale, "band": self.band,
                                                          "U": self.command_scale, "T_f": self.duration},
                "definition": DEFINITION}  # fmt: skip
