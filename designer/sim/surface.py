"""The sliding surface sigma(e1, e2) = 0 of a law, for the phase portrait.

The law's own sigma, expanded down to e1 and e2 at the spec's parameter values and evaluated by
casadi (the signed powers and saturations of the laws have no numpy printer): the curve the
trajectories should reach and slide along.  A law whose sigma depends on anything else (an
integral state, the inputs) has no fixed curve in the (e1, e2) plane: None.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from ..model import Model
from ..numeric.casadi_bridge import to_casadi

__all__ = ["sigma_surface"]


def sigma_surface(model: Model):
    """A vectorised ``sigma(e1, e2)`` of numpy arrays, or None when the law has no surface in the
    (e1, e2) plane."""
    names = {s.name for s in model.parts.signals}
    if "sigma" not in names:
        return None
    expr = model.expand(model.signal("sigma").expr, keep=(model.e1, model.e2))
    expr = sp.sympify(expr).xreplace({k: sp.Float(v) for k, v in model.param_values.items()})
    if not expr.free_symbols or not expr.free_symbols <= {model.e1, model.e2}:
        return None
    z = ca.SX.sym("z", 2)
    fn = ca.Function("sigma", [z], [to_casadi(expr, {model.e1: z[0], model.e2: z[1]})])

    def evaluate(e1, e2):
        e1, e2 = np.broadcast_arrays(np.asarray(e1, float), np.asarray(e2, float))
        flat = np.vstack([e1.ravel(), e2.ravel()])
        return np.asarray(fn.map(flat.shape[1])(flat)).reshape(e1.shape)

    return evaluate
