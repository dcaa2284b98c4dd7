"""Lowering: the symbolic systems of a spec become the IR's records, one discrete step each.

The controller's model (:func:`lower`), the simulated world of [simulation]
(:func:`build_scenario`) and the [io] maps of the fixed-rate entry (:func:`build_io`) are
lowered through one routine (:func:`lower_system`) into :mod:`designer.ir`'s records, which
the printers and the numeric evaluations read.
"""

from .io import IO_PARAMS, build_io, reference_ir
from .step import lower, lower_system
from .world import build_scenario, example_run

__all__ = ["lower", "lower_system", "build_scenario", "example_run", "build_io", "reference_ir", "IO_PARAMS"]
