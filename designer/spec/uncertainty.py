"""The optional ``[uncertainty]`` table: how the true plant may differ from the nominal one.

``designer sweep`` draws each Monte Carlo run's world from it; the controller keeps its nominal
gains and its nominal plant parameters (the compensation of (2)).  Strict like every table of
the spec: an unknown name or a malformed entry is a :class:`~designer.errors.SpecError` naming
the key.

Entries, one per name::

    m = { rel = 0.3 }                # uniform within +-30 % of the nominal value
    c = { min = 1.5, max = 2.5 }     # uniform on [min, max]
    k = { normal = 0.1 }             # normal, relative standard deviation 0.1, truncated at +-4 sd

Names: the parameters of the true plant -- ``[simulation.plant.params]``, the nominal
``[plant.params]`` when the scenario has no plant of its own, or the rig model's parameters
(``[simulation.pneumatic]``) -- and four knobs of the simulated loop:

``input_gain``
    a factor c on the plant input, c g u (nominal 1);
``delay_samples``
    extra whole samples of delay on u: ``{ min = 0, max = 3 }`` only (integers, uniform);
``sensor_noise``
    the standard deviation of the position noise (nominal ``[simulation] sensor_noise``);
``disturbance_scale``
    a factor on the scenario's disturbance w (nominal 1).

A relative spread keeps the sign of the nominal value: ``rel`` must lie in [0, 1) and ``normal``
in (0, 0.25) (so that 4 sd stay inside +-100 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..util.toml_table import Table, check_number

__all__ = ["Distribution", "Uncertain", "UncertaintySpec", "KNOBS", "parse_uncertainty", "MAX_DELAY_SAMPLES"]

#: knob name -> (the loop's world parameter, nominal value or None for "the spec's", integer)
KNOBS = {
    "input_gain": ("input_gain", 1.0, False),
    "delay_samples": ("delay_samples", 0.0, True),
    "sensor_noise": ("noise", None, False),
    "disturbance_scale": ("dist_scale", 1.0, False),
}
#: the longest extra delay the simulated loop's buffer holds (designer.ir.world.Scenario.max_delay)
MAX_DELAY_SAMPLES = 8192
#: a normal draw is truncated at this many standard deviations
TRUNCATE_SD = 4.0


@dataclass(frozen=True)
class Distribution:
    """One entry's law: ``kind`` is ``rel`` (uniform, +-a of nominal), ``range`` (uniform on
    [a, b]) or ``normal`` (relative sd a, truncated at +-4 sd)."""

    kind: str
    a: float
    b: float = 0.0
    integer: bool = False

    def draw(self, nominal: float, rng: np.random.Generator) -> float:
        """One value, from ``rng`` (the run's own generator)."""
        if self.kind == "rel":
            v = nominal * (1.0 + self.a * (2.0 * rng.random() - 1.0))
        elif self.kind == "normal":
            z = rng.standard_normal()
            while abs(z) > TRUNCATE_SD:  # rejection: P(|z| > 4) = 6e-5, so this ends at once
                z = rng.standard_normal()
            v = nominal * (1.0 + self.a * z)
        elif self.integer:
            v = float(rng.integers(int(self.a), int(self.b) + 1))
        else:
            v = self.a + (self.b - self.a) * rng.random()
        return v

    def describe(self) -> str:
        """The entry as docs/simulation.md writes it."""
        if self.kind == "rel":
            return f"uniform +-{self.a:g} (relative)"
        if self.kind == "normal":
            return f"normal, relative sd {self.a:g}, truncated at +-{TRUNCATE_SD:g} sd"
        return f"uniform{' integer' if self.integer else ''} on [{self.a:g}, {self.b:g}]"


@dataclass(frozen=True)
class Uncertain:
    """One uncertain quantity: its spec name, the world parameter it sets, its nominal value."""

    name: str
    world: str
    nominal: float
    law: Distribution


@dataclass(frozen=True)
class UncertaintySpec:
    """The parsed ``[uncertainty]`` table, in the spec's order."""

    entries: tuple = ()

    def draw(self, seed: int, index: int) -> dict:
        """``{spec name: value}`` of Monte Carlo draw ``index``: its own generator, seeded by
        ``(seed, index)``, so a draw does not depend on how the runs are split into tasks."""
        rng = np.random.default_rng([int(seed), int(index)])
        return {e.name: e.law.draw(e.nominal, rng) for e in self.entries}

    def world(self, values: dict) -> dict:
        """The loop's world parameters of a draw (spec name -> world name)."""
        by_name = {e.name: e.world for e in self.entries}
        return {by_name[k]: v for k, v in values.items()}


def _entry(t: Table, name: str, nominal: float, integer: bool) -> Distribution:
    key = t.key(name)
    raw = t.raw(name)
    if not isinstance(raw, dict):
        raise SpecError(key, "must be a table: { rel = 0.3 }, { min = 1, max = 2 } or { normal = 0.1 }")
    e = Table(raw, key)
    kinds = [k for k in ("rel", "normal", "min") if e.has(k)]
    if len(kinds) != 1:
        raise SpecError(key, "give exactly one of rel, normal or min/max")
    kind = kinds[0]
    if integer and kind != "min":
        raise SpecError(key, "delay_samples takes { min = ..., max = ... } (whole samples)")
    if kind == "rel":
        d = Distribution("rel", e.number("rel", ge=0.0, lt=1.0))
    elif kind == "normal":
        d = Distribution("normal", e.number("normal", gt=0.0, lt=1.0 / TRUNCATE_SD))
    elif integer:
        lo, hi = e.integer("min", ge=0, le=MAX_DELAY_SAMPLES), e.integer("max", ge=0, le=MAX_DELAY_SAMPLES)
        if hi < lo:
            raise SpecError(e.key("max"), f"must be at least min ({lo}), got {hi}")
        d = Distribution("range", float(lo), float(hi), integer=True)
    else:
        lo, hi = e.number("min"), e.number("max")
        if not hi > lo:
            raise SpecError(e.key("max"), f"must be greater than min ({lo!r}), got {hi!r}")
        d = Distribution("range", lo, hi)
    if kind in ("rel", "normal") and nominal == 0.0 and d.a > 0.0:
        raise SpecError(key, f"a relative spread of a nominal value of 0 is 0: give {{ min = ..., max = ... }}")
    e.finish()
    return d


def parse_uncertainty(t: Table | None, plant_params: dict, sensor_noise: float | None) -> UncertaintySpec:
    """``[uncertainty]`` against the true plant's parameters ``{name: nominal}`` (None: the spec
    has no ``[simulation]``, which the table needs)."""
    if t is None:
        return UncertaintySpec()
    if sensor_noise is None:
        raise SpecError("uncertainty", "needs a [simulation] scenario: each draw is a run of it")
    entries = []
    for name in list(t.data):
        if name in KNOBS:
            world, nominal, integer = KNOBS[name]
            nominal = sensor_noise if nominal is None else nominal
        elif name in plant_params:
            world, nominal, integer = name, float(plant_params[name]), False
        else:
            known = ", ".join(sorted(plant_params)) or "none"
            raise SpecError(t.key(name), f"not a parameter of the true plant ({known}) nor one of "
                            f"{', '.join(KNOBS)}")  # fmt: skip
        law = _entry(t, name, nominal, integer)
        if name == "sensor_noise" and law.kind == "range" and law.a < 0.0:
            raise SpecError(t.key(name), f"a standard deviation cannot be negative, got min = {law.a!r}")
        if not math.isfinite(nominal):
            raise SpecError(t.key(name), "the nominal value is not finite")
        check_number(nominal, t.key(name))
        entries.append(Uncertain(name, world, nominal, law))
    t.finish()
    return UncertaintySpec(tuple(entries))
