"""The measured battery: the generated step in closed loop, on stated runs; margins and the
(T, k) map measured by search."""

from .battery import Battery, filter_time_constant, fundamental, worker_pool
from .classify import Run, classify
from .margins import MarginSearch, nominal_margins, region_of_attraction, scenario_margins
from .tk import measure_map, measure_point
from .worlds import NOMINAL, World, declared_worlds

__all__ = ["Battery", "fundamental", "filter_time_constant", "worker_pool", "Run", "classify", "MarginSearch",
           "nominal_margins", "scenario_margins", "region_of_attraction", "measure_map", "measure_point", "World",
           "NOMINAL", "declared_worlds"]  # fmt: skip
