"""What ``designer tune`` measures on: the search worlds, the held-out worlds and the scales.

Search worlds: the ``[simulation]`` scenario's own world (its noise seed) and ``[tune]
search_draws`` draws of ``[uncertainty]`` (draws 0, 1, ... of :meth:`UncertaintySpec.draw` at
the tune seed, each with its own noise seed, :func:`designer.sweep.plan.noise_seed`) -- the same
for every law (common random numbers).

Held-out worlds, which the search never sees: ``[tune] held_out_draws`` further draws (the
indices after the search's) and two other disturbances -- the scenario's w plus a sinusoid of the
scenario's largest amplitude at 0.6 times its lowest frequency, and minus one (the opposite phase)
at 1.7 times its highest (:data:`HELD_OUT_FREQUENCY_FACTORS`) -- run through the loop's test-signal
knobs, so no new library is built.
"""

from __future__ import annotations

from ..measured import Battery
from ..measured.robustness import margin_points
from ..spec.analysis import scenario_frequencies
from ..sweep.plan import noise_seed
from .objective import Objective
from .screen import ABORT_FACTOR, BATTERY_SECONDS, BatteryCase, Screen, World

__all__ = ["HELD_OUT_FREQUENCY_FACTORS", "battery_cases", "held_out_worlds", "screen_of", "search_worlds"]

#: (sign, factor, which): the held-out sinusoids, at factor x the lowest / highest scenario frequency
HELD_OUT_FREQUENCY_FACTORS = ((1.0, 0.6, "lowest"), (-1.0, 1.7, "highest"))


def search_worlds(spec, seed: int) -> tuple:
    """The scenario's world and the search draws (module docstring)."""
    sim = spec.simulation
    out = [World("scenario", {}, int(sim.seed))]
    if spec.uncertainty.entries:
        for d in range(spec.tune.search_draws):
            draw = spec.uncertainty.draw(seed, d)
            out.append(World(f"draw {d}", spec.uncertainty.world(draw), noise_seed(seed, d)))
    return tuple(out)


def held_out_worlds(spec, seed: int) -> tuple:
    """The held-out draws and disturbances (module docstring)."""
    sim = spec.simulation
    out = []
    if spec.uncertainty.entries:
        first = spec.tune.search_draws
        for d in range(first, first + spec.tune.held_out_draws):
            draw = spec.uncertainty.draw(seed, d)
            out.append(World(f"draw {d}", spec.uncertainty.world(draw), noise_seed(seed, d)))
    found = scenario_frequencies(sim.disturbance, sim.t, spec.sample_time)
    if found is not None:
        freqs, amps = found
        amp = max(amps)
        for sign, factor, which in HELD_OUT_FREQUENCY_FACTORS:
            omega = factor * (min(freqs) if which == "lowest" else max(freqs))
            out.append(World(f"w {'+' if sign > 0 else '-'} {amp:g} sin({omega:g} t)",
                             {"test_amp": sign * amp, "test_omega": omega}, int(sim.seed)))  # fmt: skip
    return tuple(out)


def battery_cases(spec) -> tuple:
    """The short battery (:mod:`.screen`): every ``[check]`` initial error with the actuator limits,
    and at check (m)'s margin points.  (The runs without the limits are the full check's: a
    candidate that holds with them and the margins rarely fails without them, and the screen's
    cost is per run.)"""
    cs = spec.check
    gains, delay = margin_points(_Step(spec.sample_time), spec.requirements)
    variants = [("", {}, {})]
    variants += [(f" at gain x{g:g}", {"input_gain": g}, {}) for g in gains]
    variants.append((f" at +{delay} sample delay", {"delay_samples": delay}, {}))
    out = []
    for suffix, world, params in variants:
        for e0 in cs.initial_errors:
            e0n = max(abs(e0[0]), abs(e0[1]))
            out.append(BatteryCase(f"e(0) = ({e0[0]:g}, {e0[1]:g}){suffix}",
                                   Battery.initial_error_world(e0, world=world), params, e0n, cs.tolerance * e0n))  # fmt: skip
    return tuple(out)


class _Step:
    """What :func:`~designer.measured.robustness.margin_points` reads of a battery: its Ts."""

    def __init__(self, ts: float):
        self.ts = ts


def screen_of(spec, objective: Objective, band: float, transient_end: float, worlds: tuple,
              with_battery: bool = True) -> Screen:
    """The :class:`~designer.tune.screen.Screen` of ``spec``'s laws on ``worlds``."""
    ts = spec.sample_time
    n = max(1, round(spec.simulation.duration / ts))
    battery = battery_cases(spec) if with_battery else ()
    nb = max(1, round(min(spec.check.duration, BATTERY_SECONDS) / ts))
    return Screen(samples=n, sample_time=ts, transient_end=transient_end, band=band,
                  abort_e1=ABORT_FACTOR * objective.error_scale, worlds=worlds, battery=battery, battery_samples=nb,
                  cycle_accept=spec.requirements.max_limit_cycle_amplitude, objective=objective,
                  saturates=spec.actuator is not None, max_saturated_fraction=spec.tune.max_saturated_fraction,
                  estimation_limit=_estimation_limit(spec))  # fmt: skip


def _estimation_limit(spec) -> float:
    """check (est)'s bound on the relative estimation error: the requirement, else 1."""
    stated = spec.requirements.max_estimation_error_ratio
    return 1.0 if stated is None else float(stated)
