"""The continuous symbolic model of a spec's controller, its discrete step and its world."""

from .controller import Input, Model, build_model, law_model
from .discrete import DiscreteSystem, discrete_system
from .world import disturbance_with_tests, nominal_world

__all__ = ["Model", "Input", "build_model", "law_model", "DiscreteSystem", "discrete_system", "nominal_world",
           "disturbance_with_tests"]  # fmt: skip
