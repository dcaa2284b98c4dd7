"""The closed-loop engine: a controller and its world as one compiled library, run in C -- one run
per call (``CompiledLoop.run``, ``run_stats``) or many (``CompiledLoop.run_batch``)."""

from .compiled import BATCH_UNIFORM, LANES, PLANT_ERROR, STATS, CompiledLoop, plant_error, run_metrics
from .loop import BASE_COLUMNS, Loop
from .sensing import SENSING_COLUMNS, SensingRun

__all__ = ["BASE_COLUMNS", "BATCH_UNIFORM", "LANES", "PLANT_ERROR", "SENSING_COLUMNS", "STATS", "CompiledLoop",
           "Loop", "SensingRun", "plant_error", "run_metrics"]
