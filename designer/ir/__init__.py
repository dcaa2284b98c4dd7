"""Lowering: symbolic systems become one discrete step each -- the form every printer reads."""

from .io import IoSystems, build_io, reference_ir
from .lower import Assign, StepIR, lower, lower_system
from .world import MAX_DELAY, Scenario, build_scenario

__all__ = ["StepIR", "Assign", "lower", "lower_system", "Scenario", "build_scenario", "MAX_DELAY", "IoSystems",
           "build_io", "reference_ir"]  # fmt: skip
