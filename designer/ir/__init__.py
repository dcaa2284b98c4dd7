"""The intermediate representation: the records of a lowered step and of the lowered world.

Records only -- the form every printer and every numeric evaluation of the generated step
reads.  Writing them from a spec is :mod:`designer.lowering`'s work; this package imports
nothing else of designer, so the backends (:mod:`designer.codegen`) see none of the spec, the
model or the laws.
"""

from .step import Assign, Constant, Derived, Guard, InputField, OutputField, ParamField, StateField, StepIR, Update
from .world import ExampleRun, IoSystems, Scenario

__all__ = ["StepIR", "Assign", "InputField", "ParamField", "StateField", "OutputField", "Constant", "Update",
           "Derived", "Guard", "Scenario", "IoSystems", "ExampleRun"]  # fmt: skip
