"""The optional ``[fit]`` table: what ``designer fit`` matches where no log exists.

::

    [fit]
    params = ["f_coulomb", "c_leak"]          # default: the [uncertainty] entries of the plant
    [fit.targets]
    estimator_off_mean_error = { value = -0.0065, tolerance = 0.001 }   # m
    estimator_on_rms = { value = 0.001, tolerance = 0.0005 }             # m

Each target is a summary value of the ``[simulation]`` scenario's run (a publication's or an
experiment's statement), matched by least squares with the residual (model - value)/tolerance:
the tolerance is how far off the statement may be (its standard deviation).  The summaries
(:data:`TARGETS`) are measured on the plant's own position error e1 = x - x_d.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = ["TARGETS", "FitSpec", "Target", "parse_fit"]

#: target name -> its definition (designer.fit.targets measures them)
TARGETS = {
    "estimator_on_rms": "RMS of e1 with the estimator on, from [simulation] settle_time to estimator_off_at (the run's "
                        "end without one), m",
    "estimator_off_mean_error": "with the estimator off, from estimator_off_at + settle_time to the end: the DC c0 of "
                                "the least-squares fit e1 ~ c0 + a sin(w t) + b cos(w t), w the reference's frequency, m",
    "estimator_off_amplitude": "the amplitude sqrt(a^2 + b^2) of that fit's sinusoid, m",
    "estimator_off_drift": "the change over that window of a linear trend fitted beside the same terms, m",
}
#: the targets that need [simulation] estimator_off_at
OFF_TARGETS = ("estimator_off_mean_error", "estimator_off_amplitude", "estimator_off_drift")


@dataclass(frozen=True)
class Target:
    """A stated summary value and how far off it may be (> 0)."""

    value: float
    tolerance: float


@dataclass(frozen=True)
class FitSpec:
    """The parsed ``[fit]`` table: the parameters to fit (empty: the default) and the targets."""

    params: tuple = ()
    targets: dict = field(default_factory=dict)


def parse_fit(t: Table | None, sim, plant_params: dict) -> FitSpec:
    """``[fit]`` against the scenario ``sim`` (a ``SimulationSpec`` or None) and the true plant's
    parameters ``{name: value}``."""
    if t is None:
        return FitSpec()
    params = t.raw("params", [])
    if not isinstance(params, list) or not all(isinstance(p, str) for p in params):
        raise SpecError(t.key("params"), f"must be a list of parameter names, got {params!r}")
    for p in params:
        if p not in plant_params:
            raise SpecError(t.key("params"), f"{p!r} is not a parameter of the true plant (one of "
                                             f"{', '.join(list(plant_params)[:40]) or 'none'})")  # fmt: skip
    if len(set(params)) != len(params):
        raise SpecError(t.key("params"), "names a parameter twice")
    targets = {}
    tt = t.table("targets", required=False)
    if tt is not None:
        if sim is None:
            raise SpecError(tt.path, "targets are summaries of the [simulation] scenario; the spec has none")
        for name in list(tt.data):
            if name not in TARGETS:
                raise SpecError(tt.key(name), f"not a target (one of {', '.join(TARGETS)})")
            if name in OFF_TARGETS and sim.estimator_off_at is None:
                raise SpecError(tt.key(name), "needs [simulation] estimator_off_at: it is measured with the estimator "
                                              "switched off")  # fmt: skip
            raw = tt.raw(name)
            if not isinstance(raw, dict):
                raise SpecError(tt.key(name), "must be a table: { value = ..., tolerance = ... }")
            e = Table(raw, tt.key(name))
            targets[name] = Target(e.number("value"), e.number("tolerance", gt=0.0))
            e.finish()
        tt.finish()
    t.finish()
    return FitSpec(tuple(params), targets)
