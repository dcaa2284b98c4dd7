"""The nominal world of the measured battery: the spec's controller on its own nominal plant.

The battery measures the design, not a particular rig: the true plant is the nominal model of
``[plant]`` (x' = y, y' = f + g u + w), stepped by one forward-Euler step per Ts whatever the
spec's ``plant_solver`` (the checks' statements and tolerances are defined on that discrete
loop; ``designer simulate`` integrates its true plant with the spec's solver), with the reference and disturbance of ``[simulation]`` when the spec has one (each run
scales them, or replaces them by test signals).  The velocity the controller receives is exact;
where the spec estimates it with a ``[differentiator]``, the position carries the spec's sensor
noise and, with ``[io]``, goes through the sensing path -- sensor volts, noise, ADC, the [io]
position map -- as on the board.  The valve map belongs to the pneumatic plant and is left out
(the nominal plant takes u itself).
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from ..laws.base import Param
from ..spec import PlantSpec, SimulationSpec
from ..symbolic import Positive, Select
from ..symbolic.names import TEST_SIGNALS

__all__ = ["nominal_world", "disturbance_with_tests"]


def disturbance_with_tests(w, t):
    """``(expr, params)``: the spec's w with the run-time test signals of
    :data:`~designer.symbolic.names.TEST_SIGNALS` (scaled w, a sinusoid, a step)."""
    P = {n: sp.Symbol(n, real=True) for n, _, _ in TEST_SIGNALS}
    # a term scaled to zero is not evaluated at all: the battery's runs skip the spec's sines
    expr = (Select(P["dist_scale"], P["dist_scale"] * w, 0) + Select(P["test_amp"], P["test_amp"] * sp.sin(P["test_omega"] * t), 0)
            + P["test_step"] * Positive(t - P["test_step_time"]))  # fmt: skip
    return expr, [Param(n, P[n], v, d) for n, v, d in TEST_SIGNALS]


def nominal_world(spec, duration: float | None = None):
    """``spec`` with its ``[simulation]`` replaced by the nominal world (module docstring).

    Parameters of the disturbance that the nominal plant lacks (it may be written over the true
    plant's parameters) keep their true values, as parameters of the world.
    """
    sim = spec.simulation
    nominal = spec.plant
    t = sim.t if sim is not None else sp.Symbol("t", real=True)
    if sim is None:
        ref, ref_text, dist, dist_text = sp.S.Zero, "0", sp.S.Zero, "0"
        band, noise, seed, settle = None, 0.0, 1, 10.0
        dur = duration or spec.check.duration
    else:
        ref, ref_text, band, noise, seed, settle = (sim.reference, sim.reference_text, sim.settling_band,
                                                    sim.sensor_noise, sim.seed, sim.settle_time)  # fmt: skip
        dur = duration or sim.duration
        dist, dist_text = sim.disturbance, sim.disturbance_text
        sub, extra = {}, {}
        for name, sym in sim.plant.symbols.items():
            if name in ("x", "y") or sym not in dist.free_symbols:
                continue
            if name in nominal.symbols:
                sub[sym] = nominal.symbols[name]
            else:
                extra[name] = sym
        dist = dist.xreplace(sub)
        if extra:
            nominal = PlantSpec(nominal.f, nominal.g, nominal.f_text, nominal.g_text,
                                {**nominal.params, **{n: sim.plant.params[n] for n in extra}},
                                {**nominal.symbols, **extra})  # fmt: skip
    world = SimulationSpec(
        duration=dur, x0=0.0, y0=0.0, reference=ref, reference_text=ref_text, disturbance=dist,
        disturbance_text=dist_text, plant=nominal, estimator_off_at=None, settling_band=band, compare={}, t=t,
        plant_model="nominal", pneumatic=None, sensor_noise=noise if spec.differentiator is not None else 0.0, seed=seed,
        settle_time=settle, plant_solver="euler", plant_substeps=1,  # the checks' world: forward Euler at Ts
    )  # fmt: skip
    return dataclasses.replace(spec, simulation=world)
