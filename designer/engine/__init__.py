"""The closed-loop engine: a controller and its world as one compiled library, run in C."""

from .loop import BASE_COLUMNS, Loop

__all__ = ["Loop", "BASE_COLUMNS"]
