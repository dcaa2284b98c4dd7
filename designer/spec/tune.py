"""The optional ``[tune]`` table: what ``designer tune`` minimises and how it searches.

Strict like every table of the spec: an unknown key, a negative weight or a value out of range is
a :class:`~designer.errors.SpecError` naming the key.  Every key has a documented default (an
engineer's usual priorities: tracking first, the actuator's cost a tenth of it), so a spec without
the table can be tuned as it is::

    [tune]
    transient_end = 10.0            # s: where the transient part of l2(e1) ends (default below)
    max_saturated_fraction = 0.01   # the share of the run u may spend at an actuator limit
    search_draws = 2                # [uncertainty] draws every candidate is measured on
    held_out_draws = 8              # further draws the tuned design is re-measured on
    span = 10.0                     # gains are searched within [start/span, start*span] (log)
    [tune.weights]                  # J = sum of weight * term (designer.tune.objective)
    l2_transient = 1.0              # l2(e1) before transient_end / |e1(0)|
    l2_steady = 1.0                 # l2(e1) after transient_end / the settling band
    tv_u = 0.1                      # TV(u) per second / U
    max_u = 0.1                     # max |u| / U
    settling_time = 0.1             # settling time / T_f (1 when it never settles)
    energy = 0.0                    # integral of u^2 dt / (U^2 T_f)

``U`` is the actuator's larger limit magnitude, or without ``[actuator]`` the spec's own
design's max |u| in the scenario.  ``transient_end`` defaults to ``[simulation] settle_time``,
at most half the run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = ["DEFAULT_WEIGHTS", "MAX_DRAWS", "MAX_SPAN", "WEIGHT_NAMES", "TuneSpec", "parse_tune"]

#: the objective's terms and their default weights (docs/spec.md, "The [tune] section")
DEFAULT_WEIGHTS = {"l2_transient": 1.0, "l2_steady": 1.0, "tv_u": 0.1, "max_u": 0.1, "settling_time": 0.1,
                   "energy": 0.0}  # fmt: skip
WEIGHT_NAMES = tuple(DEFAULT_WEIGHTS)
#: at most this many [uncertainty] draws in the search and in the held-out set, each
MAX_DRAWS = 64
#: the widest search span (a factor either side of a gain's start, in log space)
MAX_SPAN = 1e4


@dataclass(frozen=True)
class TuneSpec:
    """The parsed ``[tune]`` table (module docstring); the defaults when the spec has none."""

    weights: dict = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    transient_end: float | None = None  # None: [simulation] settle_time, at most half the run
    max_saturated_fraction: float = 0.01
    search_draws: int = 2
    held_out_draws: int = 8
    span: float = 10.0


def parse_tune(t: Table | None, duration: float | None) -> TuneSpec:
    """``[tune]`` validated; ``duration`` is the ``[simulation]`` run's (None: the spec has no
    scenario, and the table is refused -- every candidate is measured on the scenario)."""
    if t is None:
        return TuneSpec()
    if duration is None:
        raise SpecError("tune", "needs a [simulation] scenario: designer tune measures every candidate on it")
    weights = dict(DEFAULT_WEIGHTS)
    wt = t.table("weights", required=False)
    if wt is not None:
        for name in WEIGHT_NAMES:
            weights[name] = wt.number(name, DEFAULT_WEIGHTS[name], ge=0.0, le=1e6)
        wt.finish()
        if not any(v > 0.0 for v in weights.values()):
            raise SpecError(wt.path, "at least one weight must be positive (the objective would be 0 everywhere)")
    end = t.raw("transient_end", None)
    if end is not None:
        end = t.number("transient_end", gt=0.0)
        if not end < duration:
            raise SpecError(t.key("transient_end"), f"must be below the [simulation] duration ({duration:g} s), "
                                                    f"got {end!r}")  # fmt: skip
    sat = t.number("max_saturated_fraction", TuneSpec.max_saturated_fraction, ge=0.0, le=1.0)
    search = t.integer("search_draws", TuneSpec.search_draws, ge=0, le=MAX_DRAWS)
    held = t.integer("held_out_draws", TuneSpec.held_out_draws, ge=0, le=MAX_DRAWS)
    span = t.number("span", TuneSpec.span, gt=1.0, le=MAX_SPAN)
    t.finish()
    return TuneSpec(weights, end, sat, search, held, span)
