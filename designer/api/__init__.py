"""The Python API: a design spec as an object (:class:`Design`) and its results.

The top of the stack: it may call everything the command line calls, the report included.
``import designer`` loads this package on first use of one of its names.
"""

from .design import CheckResults, Design, LawExpressions, LawRun, SimulationResult, load, verify

__all__ = ["load", "verify", "Design", "LawExpressions", "CheckResults", "SimulationResult", "LawRun"]
