"""Evaluation that shares nothing with the printers: casadi, the error loop, the float32 bound."""

from .casadi_bridge import to_casadi, to_casadi_magnitude
from .errbound import ErrorBound
from .error_loop import error_loop, euler_map
from .model_function import model_function, model_per_step, run_model

__all__ = ["to_casadi", "to_casadi_magnitude", "error_loop", "euler_map", "ErrorBound", "model_function",
           "model_per_step", "run_model"]  # fmt: skip
