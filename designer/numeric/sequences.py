"""The input sequences every target of ``designer verify`` is driven with (:mod:`designer.verification`,
item 3).

They live below the checks, so that check (dom) (:func:`designer.checks.common.domain_check`) runs
the very sequences verify will run, before anything is generated: what verify would refuse,
generate refuses first."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..model import Model, discrete_system
from ..symbolic import Select

__all__ = ["Sequence", "verify_sequences", "closed_loop_inputs", "random_inputs", "fault_inputs", "edge_inputs",
           "state_inputs", "EDGE_E1", "EDGE_E2", "MAX_CLOSED_LOOP_SAMPLES", "STATE_FACTORS"]  # fmt: skip

EDGE_E2 = (0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, 1e-200,
           -1e-100, 1e-16, -1e-8, 1.0, -1.0, 1e3, -1e3)  # fmt: skip
EDGE_E1 = (0.0, 1e-300, -0.5, 1.0)
#: the closed-loop sequence runs the Python reference sample by sample: at most this many
MAX_CLOSED_LOOP_SAMPLES = 20_000
#: the states sequence sets each state to these multiples of state_max (and 0, +-1): inside, at
#: and beyond the clamp, and the decades a wrong state_max would cut
STATE_FACTORS = (1e-6, 1e-4, 1e-3, 0.01, 0.5, 0.999999, 1.0, 1.000001, 1.5, 2.0)


@dataclass
class Sequence:
    """Input rows, and for the states sequence the state set before each step.

    ``nominal``: finite inputs within ``input_max`` a working design must not fault on;
    ``states``: (N, number of states) values set before each step, NaN keeping the state."""

    name: str
    inputs: np.ndarray  # (N, 6): x, y, xd, xd_dot, xd_ddot, ude_enable
    require_finite: bool = False
    nominal: bool = False
    states: np.ndarray | None = None


def closed_loop_inputs(model: Model, ref, duration=2.0):
    """Inputs seen by the Python reference closing the loop around the nominal plant (Euler)."""
    spec = model.spec
    x, y = model.sym("x"), model.sym("y")
    vals = {sym: v for sym, v in ((spec.plant.symbols[n], v) for n, v in spec.plant.params.items())}
    f = sp.lambdify((x, y), spec.plant.f.subs(vals), "math")
    g = sp.lambdify((x, y), spec.plant.g.subs(vals), "math")
    ts = spec.sample_time
    n = min(int(round(duration / ts)), MAX_CLOSED_LOOP_SAMPLES)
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


def fault_inputs(n=600, seed=7, input_max=1e3):
    """Random inputs with NaN, +-inf and values just or far beyond +-``input_max`` injected into
    random fields of ~10 % of the samples, then each field in turn at +-input_max exactly, one
    ulp beyond, NaN and +-inf: every output must stay finite (the guard) and C, Python and the
    model must agree."""
    rng = np.random.default_rng(seed)
    rows = np.column_stack([rng.normal(0, 0.3, (n, 5)), rng.integers(0, 2, n)])
    bad = rng.random(n) < 0.1
    cols = rng.integers(0, 5, n)
    beyond = input_max * (1.0 + 1e-12)
    vals = rng.choice([np.nan, np.inf, -np.inf, beyond, -beyond, 1e300, -input_max], n)  # -input_max: still valid
    rows[bad, cols[bad]] = vals[bad]
    # every input field in turn exactly at +-input_max (valid), one ulp beyond (fault 1), NaN and
    # +-inf, the others moderate: the guard's bound and its comparison are exercised per field
    edge = [input_max, -input_max, math.nextafter(input_max, math.inf), -math.nextafter(input_max, math.inf),
            math.nan, math.inf, -math.inf]  # fmt: skip
    per = np.column_stack([rng.normal(0, 0.3, (5 * len(edge), 5)), rng.integers(0, 2, 5 * len(edge))])
    for j in range(5):
        per[j * len(edge) : (j + 1) * len(edge), j] = edge
    return np.vstack([rows, per])


def state_inputs(model: Model, seed=11, repeats=3):
    """Rows with every state set before the step: each state in turn at 0, +-1, +-inf and the
    :data:`STATE_FACTORS` of +-state_max (the others at random moderate values), moderate random
    inputs -- the state clamp acts, a state_max other than the spec's shows, and a non-finite
    state takes the numeric fault path."""
    ds = discrete_system(model)
    names = [st.name for st in ds.states]
    # a flag state (the condition of a select, as the differentiator's first-sample flag) is a
    # mode, not a value: it is set to 0, the running mode, in every row
    flags = {e.args[0] for sg in ds.signals for e in sg.expr.atoms(Select) if e.args[0].is_Symbol}
    is_flag = [st.symbol in flags for st in ds.states]
    smax = model.spec.limits.state_max
    # +-inf: a non-finite state (memory gone bad) must take the numeric fault path, not reach u
    levels = [0.0, 1.0, -1.0, math.inf, -math.inf] + [s * f * smax for f in STATE_FACTORS for s in (1.0, -1.0)]
    rng = np.random.default_rng(seed)
    rows, states = [], []
    for _ in range(repeats):
        for j in range(len(names)):
            if is_flag[j]:
                continue
            for v in levels:
                st = np.where(is_flag, 0.0, rng.normal(0.0, 0.3, len(names)))
                st[j] = v
                states.append(st)
                rows.append([*rng.normal(0.0, 0.3, 5), int(rng.integers(0, 2))])
    if not rows:
        return np.zeros((0, 6)), np.zeros((0, len(names)))
    return np.array(rows), np.array(states)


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
    seqs = [
        Sequence("closed_loop", closed_loop_inputs(model, ref, duration=0.5 if f32 else 2.0), nominal=True),
        Sequence("random", random_inputs(), nominal=True),
        Sequence("edge_e2", edge_inputs(), require_finite=True, nominal=True),
        Sequence("faults", fault_inputs(input_max=model.spec.limits.input_max), require_finite=True),
    ]
    rows, states = state_inputs(model)
    if len(rows):
        seqs.append(Sequence("states", rows, states=states))
    return seqs
