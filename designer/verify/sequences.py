"""The input sequences every target is driven with (:mod:`designer.verify`, item 3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..model import Model

__all__ = ["Sequence", "verify_sequences", "closed_loop_inputs", "random_inputs", "fault_inputs", "edge_inputs",
           "EDGE_E1", "EDGE_E2"]  # fmt: skip

EDGE_E2 = (0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, 1e-200,
           -1e-100, 1e-16, -1e-8, 1.0, -1.0, 1e3, -1e3)  # fmt: skip
EDGE_E1 = (0.0, 1e-300, -0.5, 1.0)


@dataclass
class Sequence:
    name: str
    inputs: np.ndarray  # (N, 6): x, y, xd, xd_dot, xd_ddot, ude_enable
    require_finite: bool = False


def closed_loop_inputs(model: Model, ref, duration=2.0):
    """Inputs seen by the Python reference closing the loop around the nominal plant (Euler)."""
    spec = model.spec
    x, y = model.sym("x"), model.sym("y")
    vals = {sym: v for sym, v in ((spec.plant.symbols[n], v) for n, v in spec.plant.params.items())}
    f = sp.lambdify((x, y), spec.plant.f.subs(vals), "math")
    g = sp.lambdify((x, y), spec.plant.g.subs(vals), "math")
    ts = spec.sample_time
    n = int(round(duration / ts))
    ctrl = ref.Controller()
    xs, ys = 0.0, 0.0
    rows = np.empty((n, 6))
    for kk in range(n):
        t = kk * ts
        xd, xdd, xddd = math.sin(t), math.cos(t), -math.sin(t)
        ude = 0 if 1.0 <= t < 1.5 else 1  # exercise the estimator switch-off too
        rows[kk] = (xs, ys, xd, xdd, xddd, ude)
        out = ctrl.step(xs, ys, xd, xdd, xddd, ude_enable=ude)
        w = 0.5 * math.sin(3.0 * t) + 0.2
        try:
            xs, ys = xs + ts * ys, ys + ts * (f(xs, ys) + g(xs, ys) * out.u + w)
        except (OverflowError, ZeroDivisionError, ValueError):  # math raises where C gives inf/nan
            xs = math.nan
        if not (math.isfinite(xs) and math.isfinite(ys)):
            rows = rows[: kk + 1]
            break
    return rows


def random_inputs(n=3000, seed=20261213):
    """``n`` seeded random input rows over nine decades, with e1 = 0 and e2 = 0 exactly mixed in."""
    rng = np.random.default_rng(seed)

    def spread(size):  # magnitudes over nine decades, random signs, some exact zeros
        v = rng.choice([-1.0, 1.0], size) * 10.0 ** rng.uniform(-8, 1, size)
        v[rng.random(size) < 0.05] = 0.0
        return v

    rows = np.column_stack([spread(n), spread(n), spread(n), spread(n), spread(n), rng.integers(0, 2, n)])
    # some samples with y == xd_dot exactly (e2 = 0) and x == xd (e1 = 0)
    idx = rng.random(n) < 0.1
    rows[idx, 1] = rows[idx, 3]
    idx = rng.random(n) < 0.1
    rows[idx, 0] = rows[idx, 2]
    return rows


def fault_inputs(n=600, seed=7):
    """Random inputs with NaN and +-inf injected into random fields of ~10 % of the samples:
    every output must stay finite (the guard) and C, Python and the model must agree."""
    rng = np.random.default_rng(seed)
    rows = np.column_stack([rng.normal(0, 0.3, (n, 5)), rng.integers(0, 2, n)])
    bad = rng.random(n) < 0.1
    cols = rng.integers(0, 5, n)
    vals = rng.choice([np.nan, np.inf, -np.inf], n)
    rows[bad, cols[bad]] = vals[bad]
    return rows


def edge_inputs():
    """Edge cases of e2 (0, -0, +-1e-300, subnormals, ...) on and off the surface, the estimator on
    and off."""
    rows = []
    for ude in (1, 0):
        for e1 in EDGE_E1:
            for e2 in EDGE_E2:
                rows.append((e1, e2, 0.0, 0.0, 0.0, ude))
    return np.array(rows)


def verify_sequences(model: Model, ref) -> list[Sequence]:
    """The input sequences every target is driven with (module docstring, item 3)."""
    f32 = model.spec.precision == "float32"
    return [
        Sequence("closed_loop", closed_loop_inputs(model, ref, duration=0.5 if f32 else 2.0)),
        Sequence("random", random_inputs()),
        Sequence("edge_e2", edge_inputs(), require_finite=True),
        Sequence("faults", fault_inputs(), require_finite=True),
    ]
