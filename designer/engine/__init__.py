"""The closed-loop engine: a controller and its world as one compiled library, run in C."""

from .compiled import STATS, CompiledLoop
from .loop import BASE_COLUMNS, Loop

__all__ = ["Loop", "CompiledLoop", "BASE_COLUMNS", "STATS"]
