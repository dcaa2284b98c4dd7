"""The optional spec tables of the analysis: ``[analysis]`` and ``[requirements]``.

Both tables are strict like every other table of the spec (an unknown key is a
:class:`~designer.errors.SpecError` naming it).  Everything has a documented default, so a spec
without them keeps working and the analysis still runs.

``[analysis]``::

    disturbance_frequencies = [1.0]   # rad/s, 1..16 values, each below the Nyquist frequency pi/Ts
    disturbance_amplitudes = [1.0]    # optional, same length: amplitude of w at each frequency
    sigma0 = 1.0                      # optional: the initial sigma of the u_n transient
    operating_e2 = 0.1                # optional, p != q only: |e2| of the linearisation point
    grid_T = [1e-3, 1e-1]             # optional: T range of the (T, k) map, s
    grid_k = [0.1, 10.0]              # optional (order 2 only): k range of the (T, k) map
    grid_points = 9                   # optional: points per axis of the map (3..25)

``[requirements]`` (each optional; a stated one becomes a check that fails with an error)::

    max_estimation_error_ratio = 0.05 # |w~/w| at every disturbance frequency and in the scenario
    max_un_peak = 500.0               # peak |u_n| of the transient from sigma(0) = sigma0
    min_phase_margin_deg = 30.0       # of the linearised loop, sampled, one-sample delay
    min_gain_margin_db = 6.0          # distance of the nearest gain that destabilises, dB
    min_delay_margin_s = 1e-3         # extra loop delay the linearised loop tolerates
    max_step_overshoot = 0.2          # overshoot of w_hat for a step in w (Gf and measured)
    max_limit_cycle_amplitude = 1e-4  # a sustained |e1| the measured loop may keep (a limit cycle)
    max_velocity_error_ratio = 0.2    # RMS(y_hat - y)/RMS(y) of the [differentiator], measured
    max_velocity_bias = 0.1           # |slope - 1| of y_hat on y (least squares) in the same runs

Check (dif) applies its defaults where the last two are not stated: a ratio of at most 0.5 and a
bias of at most 0.2 (:data:`designer.checks.common.DIF_DEFAULTS`).
"""

from __future__ import annotations

import math

import sympy as sp
from dataclasses import dataclass, fields

from ..errors import SpecError
from ..util.toml_table import Table, check_number

#: the frequency the analysis uses when the spec names none (rad/s)
DEFAULT_FREQUENCY = 1.0
MAX_FREQUENCIES = 16


@dataclass(frozen=True)
class AnalysisSpec:
    """Settings of ``designer analyze`` and of the frequency-response checks (all optional)."""

    disturbance_frequencies: tuple = (DEFAULT_FREQUENCY,)
    disturbance_amplitudes: tuple | None = None  # None: 1 per frequency (gains per unit w)
    sigma0: float | None = None  # None: the largest |sigma(e(0))| of [check].initial_errors
    operating_e2: float | None = None  # None: see designer.analysis.transfer.operating_point
    grid_T: tuple | None = None  # None: [T/10, 10 T]
    grid_k: tuple | None = None  # None: [min(0.2, k/2), max(5, 2k)]
    grid_points: int = 9

    def test_signals(self) -> tuple[list, list]:
        """``(frequencies, amplitudes)`` of the disturbance test signals; amplitude 1 (gains per
        unit w) where none is stated."""
        freqs = list(self.disturbance_frequencies)
        amps = list(self.disturbance_amplitudes) if self.disturbance_amplitudes else [1.0] * len(freqs)
        return freqs, amps


@dataclass(frozen=True)
class RequirementsSpec:
    """Thresholds the spec demands; ``None`` is "not required"."""

    max_estimation_error_ratio: float | None = None
    max_un_peak: float | None = None
    min_phase_margin_deg: float | None = None
    min_gain_margin_db: float | None = None
    min_delay_margin_s: float | None = None
    max_step_overshoot: float | None = None
    max_limit_cycle_amplitude: float | None = None
    max_velocity_error_ratio: float | None = None
    max_velocity_bias: float | None = None

    def stated(self) -> dict:
        """``{name: limit}`` of the requirements the spec states, in declaration order."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}


def _positive_list(t: Table, name: str, max_len: int) -> tuple:
    arr = t.array(name)
    key = t.key(name)
    if not 1 <= len(arr) <= max_len:
        raise SpecError(key, f"must hold 1 to {max_len} numbers, got {len(arr)}")
    return tuple(check_number(v, f"{key}[{i}]", gt=0.0) for i, v in enumerate(arr))


def _range(t: Table, name: str) -> tuple:
    arr = t.array(name)
    key = t.key(name)
    if len(arr) != 2:
        raise SpecError(key, "must be a pair [low, high]")
    lo, hi = (check_number(v, f"{key}[{i}]", gt=0.0) for i, v in enumerate(arr))
    if not lo < hi:
        raise SpecError(key, f"low must be below high, got [{lo!r}, {hi!r}]")
    return lo, hi


def scenario_frequencies(disturbance, tsym, sample_time: float):
    """``(frequencies, amplitudes)`` of the sinusoids of t in a [simulation] disturbance --
    ``a*sin(w*t + phi)`` and ``a*cos(w*t + phi)`` terms with constant a, w (amplitudes of one
    frequency added), below the Nyquist frequency, the largest :data:`MAX_FREQUENCIES` -- or None
    when it has none (a constant, or terms in x and y only)."""
    if disturbance is None:
        return None
    found = {}
    for term in sp.Add.make_args(sp.expand(disturbance)):
        coeff, rest = term.as_coeff_Mul()
        if not isinstance(rest, (sp.sin, sp.cos)) or not coeff.is_number:
            continue
        arg = sp.expand(rest.args[0])
        w = arg.coeff(tsym, 1)
        if not w.is_number or (arg - w * tsym).has(tsym) or not w.is_nonzero:
            continue
        w = abs(float(w))
        if 0.0 < w < math.pi / sample_time and math.isfinite(w):
            found[w] = found.get(w, 0.0) + abs(float(coeff))
    found = {w: a for w, a in found.items() if a > 0.0}
    if not found:
        return None
    top = sorted(found, key=lambda w: -found[w])[:MAX_FREQUENCIES]
    freqs = tuple(sorted(top))
    return freqs, tuple(found[w] for w in freqs)


def parse_analysis(t: Table | None, estimator_filter, sample_time: float, scenario=None) -> AnalysisSpec:
    """Validate ``[analysis]``; ``estimator_filter`` is the law's (:meth:`designer.laws.Law.estimator_filter`,
    None for a law without one): only a second-order filter has a damping k to sweep.

    ``scenario``: the ``(frequencies, amplitudes)`` of the [simulation] disturbance
    (:func:`scenario_frequencies`), the defaults of the disturbance test signals; without one,
    :data:`DEFAULT_FREQUENCY` at amplitude 1."""
    if t is None:
        if scenario is None:
            return AnalysisSpec()
        return AnalysisSpec(disturbance_frequencies=scenario[0], disturbance_amplitudes=scenario[1])
    freqs, amps = scenario if scenario is not None else ((DEFAULT_FREQUENCY,), None)
    if t.has("disturbance_frequencies"):
        amps = None
        freqs = _positive_list(t, "disturbance_frequencies", MAX_FREQUENCIES)
        nyquist = math.pi / sample_time
        for i, w in enumerate(freqs):
            if w >= nyquist:
                raise SpecError(
                    f"{t.key('disturbance_frequencies')}[{i}]",
                    f"{w!r} rad/s is not below the Nyquist frequency pi/Ts = {nyquist:.6g} rad/s",
                )
    if t.has("disturbance_amplitudes"):
        amps = _positive_list(t, "disturbance_amplitudes", MAX_FREQUENCIES)
        if len(amps) != len(freqs):
            raise SpecError(
                t.key("disturbance_amplitudes"),
                f"must have one amplitude per disturbance frequency ({len(freqs)}), got {len(amps)}",
            )
    # absent optional keys are still marked as known, so an unknown-key error lists them
    t.used.update(("disturbance_frequencies", "disturbance_amplitudes", "sigma0", "operating_e2"))
    sigma0 = t.number("sigma0", gt=0.0) if t.has("sigma0") else None
    e2 = t.number("operating_e2", gt=0.0) if t.has("operating_e2") else None
    grid_T = _range(t, "grid_T") if t.has("grid_T") else None
    t.used.add("grid_T")
    grid_k = None
    if t.has("grid_k"):
        if estimator_filter is None or estimator_filter.order != 2:
            raise SpecError(t.key("grid_k"), "only a second-order filter (order = 2) has a damping k to sweep")
        grid_k = _range(t, "grid_k")
    t.used.add("grid_k")
    points = t.integer("grid_points", 9, ge=3, le=25)
    t.finish()
    return AnalysisSpec(
        disturbance_frequencies=freqs,
        disturbance_amplitudes=amps,
        sigma0=sigma0,
        operating_e2=e2,
        grid_T=grid_T,
        grid_k=grid_k,
        grid_points=points,
    )


def parse_requirements(t: Table | None) -> RequirementsSpec:
    """Validate ``[requirements]``."""
    if t is None:
        return RequirementsSpec()
    vals = {}
    for f in fields(RequirementsSpec):
        if not t.has(f.name):
            t.used.add(f.name)
            continue
        if f.name == "min_phase_margin_deg":
            vals[f.name] = t.number(f.name, gt=0.0, lt=180.0)
        elif f.name in ("max_step_overshoot", "min_gain_margin_db", "min_delay_margin_s"):
            # a margin of 0 requires none: check (m) then measures no point on that side
            vals[f.name] = t.number(f.name, ge=0.0)
        else:
            vals[f.name] = t.number(f.name, gt=0.0)
    t.finish()
    return RequirementsSpec(**vals)
