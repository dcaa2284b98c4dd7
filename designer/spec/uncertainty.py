"""The optional ``[uncertainty]`` table: how the true plant may differ from the nominal one.

``designer sweep`` draws each Monte Carlo run's world from it; the controller keeps its nominal
gains and its nominal plant parameters (the compensation of (2)).  Strict like every table of
the spec: an unknown name or a malformed entry is a :class:`~designer.errors.SpecError` naming
the key.

Entries, one per name::

    m = { rel = 0.3 }                # uniform within +-30 % of the nominal value
    c = { min = 1.5, max = 2.5 }     # uniform on [min, max]
    a = { min = 1e-12, max = 1e-9, log = true }  # log-uniform: uniform in ln a (0 < min), for decades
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

Every draw must be a plant the loop can run (:func:`refuse_vanishing_gain`,
:func:`refuse_outside_domain`): the ranges may not make the true plant's input gain c g vanish or
change sign -- proven by interval arithmetic (:mod:`designer.symbolic.intervals`) over the box of
the ranges (each :meth:`Distribution.support`) and the operating range |x|, |y| <= ``[limits]
input_max``, each range split into :data:`SPLITS` pieces to tame the arithmetic's over-estimate
-- and a rig parameter's range must lie where ``[simulation.pneumatic]`` would accept its value.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
import sympy as sp

from ..errors import SpecError
from ..symbolic.intervals import Undefined, interval
from ..util.toml_table import Table, check_number

__all__ = ["Distribution", "Uncertain", "UncertaintySpec", "KNOBS", "parse_uncertainty", "MAX_DELAY_SAMPLES",
           "refuse_vanishing_gain", "refuse_outside_domain", "SPLITS", "MAX_BOXES"]  # fmt: skip

#: knob name -> (the loop's world parameter, nominal value or None for "the spec's", integer)
KNOBS = {
    "input_gain": ("input_gain", 1.0, False),
    "delay_samples": ("delay_samples", 0.0, True),
    "sensor_noise": ("noise", None, False),
    "disturbance_scale": ("dist_scale", 1.0, False),
}
#: the longest extra delay the simulated loop's buffer holds, samples (the lowering's Scenario.max_delay)
MAX_DELAY_SAMPLES = 8192
#: a normal draw is truncated at this many standard deviations
TRUNCATE_SD = 4.0
#: pieces each range is split into when the interval test of one entry alone decides: the
#: arithmetic's over-estimate shrinks with the width of the intervals
SPLITS = 16
#: sub-boxes at most when all of g's uncertain entries are tested together
MAX_BOXES = 256


@dataclass(frozen=True)
class Distribution:
    """One entry's law: ``kind`` is ``rel`` (uniform, +-a of nominal), ``range`` (uniform on
    [a, b]; with ``log`` uniform in ln v on [ln a, ln b], 0 < a) or ``normal`` (relative sd a,
    truncated at +-4 sd)."""

    kind: str
    a: float
    b: float = 0.0
    integer: bool = False
    log: bool = False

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
        elif self.log:
            v = math.exp(math.log(self.a) + (math.log(self.b) - math.log(self.a)) * rng.random())
        else:
            v = self.a + (self.b - self.a) * rng.random()
        return v

    def support(self, nominal: float) -> tuple[float, float]:
        """``(lo, hi)``: every value :meth:`draw` can return for ``nominal``."""
        if self.kind in ("rel", "normal"):
            spread = self.a if self.kind == "rel" else self.a * TRUNCATE_SD
            ends = (nominal * (1.0 - spread), nominal * (1.0 + spread))
            return min(ends), max(ends)
        return self.a, self.b

    def quantile(self, nominal: float, p: float) -> float:
        """The value at probability ``p`` in [0, 1] of this law (0 and 1: the ends of
        :meth:`support`, the corners the measured battery runs); an integer range rounds to a
        whole sample."""
        p = min(1.0, max(0.0, float(p)))
        if self.kind == "rel":
            return nominal * (1.0 + self.a * (2.0 * p - 1.0))
        if self.kind == "normal":
            nd = NormalDist()
            lo = nd.cdf(-TRUNCATE_SD)  # the truncated law's probability maps into [lo, 1 - lo], inside (0, 1)
            z = nd.inv_cdf(lo + p * (1.0 - 2.0 * lo))
            return nominal * (1.0 + self.a * max(-TRUNCATE_SD, min(TRUNCATE_SD, z)))
        if self.log:
            return math.exp(math.log(self.a) + (math.log(self.b) - math.log(self.a)) * p)
        v = self.a + (self.b - self.a) * p
        return float(round(v)) if self.integer else v

    def describe(self) -> str:
        """The entry as docs/simulation.md writes it."""
        if self.kind == "rel":
            return f"uniform +-{self.a:g} (relative)"
        if self.kind == "normal":
            return f"normal, relative sd {self.a:g}, truncated at +-{TRUNCATE_SD:g} sd"
        if self.log:
            return f"log-uniform on [{self.a:g}, {self.b:g}]"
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
        log = e.raw("log", False)
        if not isinstance(log, bool):
            raise SpecError(e.key("log"), f"must be true or false, got {log!r}")
        if log and not lo > 0.0:
            raise SpecError(e.key("min"), f"a log-uniform range (log = true) needs min > 0, got {lo!r}")
        d = Distribution("range", lo, hi, log=log)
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


def _pieces(lo: float, hi: float, n: int) -> list[tuple[float, float]]:
    edges = np.linspace(lo, hi, n + 1) if hi > lo else np.array([lo, hi])
    return [(float(a), float(b)) for a, b in itertools.pairwise(edges)]


def _keeps_sign(gain: sp.Expr, ratio: sp.Expr, box: dict) -> str | None:
    """None when interval arithmetic proves on ``box`` that ``gain`` (c g) is non-zero, or that
    ``ratio`` (c g over the nominal g) is positive -- then c g has the nominal sign wherever the
    nominal g is non-zero and vanishes nowhere else; else what it found instead."""
    try:
        r = interval(ratio, box)
        if r.a > 0:
            return None
    except Undefined:
        pass
    try:
        v = interval(gain, box)
    except Undefined as exc:
        return f"c g may be undefined there ({exc})"
    if v.a > 0 or v.b < 0:
        return None
    return f"c g within [{float(v.a):.4g}, {float(v.b):.4g}], which holds 0"


def refuse_vanishing_gain(unc: UncertaintySpec, g: sp.Expr | None, symbols: dict, params: dict,
                          xy_bound: float) -> None:
    """Refuse ``[uncertainty]`` ranges that can make the true plant's input gain c g vanish or
    change sign (the compensation divides by the nominal g, so a true c g of the other sign
    drives the loop away, and a vanishing one leaves it uncontrolled).

    Parameters
    ----------
    unc : UncertaintySpec
        The parsed table; its ``input_gain`` entry is c (nominal 1).
    g : sympy.Expr or None
        The true plant's g over ``symbols`` (None: the rig, whose input enters through the valve
        model; then c alone must keep its sign).
    symbols : dict
        ``{name: symbol}`` of g: ``x``, ``y`` and the true plant's parameters.
    params : dict
        ``{name: nominal value}`` of the true plant's parameters (those without an entry stay
        at it).
    xy_bound : float
        The operating range |x|, |y| <= ``[limits] input_max``, where g is evaluated.

    Raises
    ------
    SpecError
        ``uncertainty.<name>``, the entry whose range alone can do it (or the first entry of g
        when only their ranges together can).
    """
    g = sp.S.One if g is None else g
    c = next((e for e in unc.entries if e.name == "input_gain"), None)
    shown = sp.Symbol("input_gain") * g if c is not None else g  # the message's
    g, by_symbol = _uncertain_g(unc, g, symbols, params)
    if c is None and not by_symbol:
        return
    c_sym = sp.Dummy("c", real=True)
    entries = dict(by_symbol)
    if c is not None:
        entries[c_sym] = c
    nominal = {s: sp.Rational(e.nominal) for s, e in by_symbol.items()}
    gain = (c_sym if c is not None else sp.S.One) * g
    g0 = g.xreplace(nominal)
    ratio = sp.cancel(gain / g0) if g0 != 0 else sp.nan
    base = _operating_box(g, symbols, xy_bound)
    at_nominal = {s: (float(v), float(v)) for s, v in nominal.items()}
    if c is not None:
        at_nominal[c_sym] = (c.nominal, c.nominal)
    where, expr = _refusal_words(base, xy_bound, c is not None, shown)
    alone = _unkept_alone(entries, gain, ratio, base, at_nominal)
    if alone is not None:
        raise _vanishing_gain_error(alone[0], alone[1], "its range", where, expr)
    if len(entries) > 1:  # together: a product of their ranges may reach what none does alone
        found = _unkept_together(entries, gain, ratio, base)
        if found is not None:
            scope = "the ranges of " + ", ".join(e.name for e in entries.values()) + " together"
            raise _vanishing_gain_error(next(iter(entries.values())), found, scope, where, expr)


def _refusal_words(base: dict, xy_bound: float, has_c: bool, shown: sp.Expr) -> tuple[str, str]:
    """``(where, expr)`` of a refusal: the operating range when g has x or y, and the gain tested."""
    where = f" and |x|, |y| <= {xy_bound:g} ([limits] input_max)" if base else ""
    return where, f"{'c g' if has_c else 'g'} = {shown}"


def _uncertain_g(unc: UncertaintySpec, g: sp.Expr, symbols: dict, params: dict) -> tuple[sp.Expr, dict]:
    """``(g, {symbol: entry})``: g with the parameters that have no entry at their nominal values,
    and the entries of the symbols it still has."""
    uncertain = {e.name for e in unc.entries}
    g = g.xreplace({symbols[n]: sp.Rational(v) for n, v in params.items() if n in symbols and n not in uncertain})
    free = g.free_symbols
    return g, {symbols[e.name]: e for e in unc.entries if e.name in symbols and symbols[e.name] in free}


def _operating_box(g: sp.Expr, symbols: dict, xy_bound: float) -> dict:
    """``{symbol: (-xy_bound, xy_bound)}`` of the x and y that ``g`` has."""
    free = g.free_symbols
    return {s: (-xy_bound, xy_bound) for s in (symbols.get("x"), symbols.get("y")) if s is not None and s in free}


def _unkept_alone(entries: dict, gain: sp.Expr, ratio: sp.Expr, base: dict, at_nominal: dict):
    """``(entry, found)`` of the first entry whose range alone (the others at their nominal
    values) is not proven to keep the sign of c g, with what :func:`_keeps_sign` found; None."""
    for s, e in entries.items():
        for piece in _pieces(*e.law.support(e.nominal), SPLITS):
            found = _keeps_sign(gain, ratio, {**base, **at_nominal, s: piece})
            if found is not None:
                return e, found
    return None


def _unkept_together(entries: dict, gain: sp.Expr, ratio: sp.Expr, base: dict) -> str | None:
    """What :func:`_keeps_sign` found on the first sub-box of all the entries' ranges together
    (at most :data:`MAX_BOXES`) not proven to keep the sign of c g; None."""
    k = max(1, int(MAX_BOXES ** (1.0 / len(entries))))
    axes = [[(s, p) for p in _pieces(*e.law.support(e.nominal), k)] for s, e in entries.items()]
    for cell in itertools.product(*axes):
        found = _keeps_sign(gain, ratio, {**base, **dict(cell)})
        if found is not None:
            return found
    return None


def _vanishing_gain_error(entry: Uncertain, found: str, scope: str, where: str, expr: str) -> SpecError:
    """The refusal of ``entry`` (``scope``: its range alone, or the ranges together)."""
    lo, hi = entry.law.support(entry.nominal)
    return SpecError(f"uncertainty.{entry.name}",
                     f"{scope} ({lo:g} .. {hi:g} for {entry.name}) can make the true plant's input gain vanish or "
                     f"change sign: interval arithmetic over the ranges{where} cannot show that {expr} keeps the "
                     f"sign of its nominal value ({found}); narrow the range")  # fmt: skip


def refuse_outside_domain(unc: UncertaintySpec, bounds: dict) -> None:
    """Refuse an entry whose range leaves its parameter's domain: ``bounds`` maps a name to the
    keyword bounds of :func:`~designer.util.toml_table.check_number` its value must meet (the
    rig's parameters: :func:`designer.plants.pneumatic.parameter_bounds`), and both ends of the
    range a draw can reach are held to them."""
    for e in unc.entries:
        if e.name not in bounds:
            continue
        lo, hi = e.law.support(e.nominal)
        for end in (lo, hi):
            try:
                check_number(end, e.name, **bounds[e.name])
            except SpecError as exc:
                raise SpecError(f"uncertainty.{e.name}", f"draws reach {end:g} ({lo:g} .. {hi:g}), where the value "
                                                         f"{exc.message}") from None  # fmt: skip
