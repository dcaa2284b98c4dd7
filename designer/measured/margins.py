"""Gain and delay margins of the nonlinear sampled loop, measured by search.

A margin is the factor c on the plant's input gain (true plant y' = f + c g u + w, or on the
rig the valve command before the valve map) -- or the number of extra whole samples of delay
on u -- at which the loop stops holding.  "Holds" is the battery's verdict:

* on the nominal world: every ``[check]`` initial error settles, or keeps a steady oscillation
  whose amplitude -- in the units of x, never a fraction of |e(0)| -- is within the cycle bound
  (:func:`designer.measured.battery.cycle_bound`: ``[requirements] max_limit_cycle_amplitude``,
  else a tenth of the settling band, else 1e-4), with the actuator limits; so the margins are
  where the steady cycle amplitude crosses that bound, and do not move with the starts;
* on a plant model of its own (``[simulation] plant_model = "pneumatic"``, the rig with its
  sensing path): the ``[simulation]`` scenario with the estimator on, whose |e1| over the last
  tenth of the run stays within ``[simulation] settling_band`` (default 2 % of max |x_d|).

The search scans outward from 1 by factors of 2 (gain, within [1e-2, 1e2]) or doubling sample
counts (delay, up to the loop's delay buffer), then bisects the first bracket to
:data:`GAIN_RESOLUTION` (a factor) or to one sample.  It assumes the loop holds at the nominal
point and finds the *first* boundary from there; a loop that recovers beyond it is not looked
for.

:meth:`MarginSearch.curves` gives the steady amplitude along the gain and delay axes (null where
the loop fails: it diverges, grows or faults), and :func:`region_of_attraction` the largest box
of initial errors, on a grid, from which the loop settles.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..engine import PLANT_ERROR, Loop
from ..spec import Spec
from .battery import Battery, worker_pool
from .classify import FAILED

__all__ = ["MarginSearch", "nominal_margins", "scenario_margins", "region_of_attraction", "GAIN_RANGE",
           "GAIN_RESOLUTION", "ROA_SCALES"]  # fmt: skip

GAIN_RANGE = (1e-2, 1e2)
GAIN_RESOLUTION = 1.02
#: the box scales of :func:`region_of_attraction`, times the [check] initial errors' extent
ROA_SCALES = tuple(2.0**k for k in range(-4, 11))


@dataclass
class MarginSearch:
    """A holds(gain, delay) predicate and its description; :meth:`gain` and :meth:`delay`
    search it."""

    holds_at: Callable[[float, int], bool]
    basis: str
    ts: float
    max_delay: int
    #: the steady amplitude of e1 at (gain, delay), in the units of x (None: the loop fails there)
    amplitude_at: Callable[[float, int], float | None] | None = None
    bound: float | None = None

    def curves(self) -> dict:
        """``cycle_amplitude_vs_gain`` and ``cycle_amplitude_vs_delay``: ``[[scale, amplitude], ...]``
        and ``[[delay_s, amplitude], ...]``, the gain doubled up and halved down from 1 within
        :data:`GAIN_RANGE` and the delay doubled from 0 to the delay buffer, each side until two
        points in a row do not hold (:attr:`holds_at`); amplitude None where the loop fails."""
        if self.amplitude_at is None:
            return {}

        def walk(points, at, holds):
            out, bad = [], 0
            for x in points:
                out.append(at(x))
                bad = 0 if holds(x) else bad + 1  # the search's own verdict (its runs are remembered)
                if bad >= 2:
                    break
            return out

        up = [GAIN_RANGE[1] / 2.0**k for k in range(int(math.log2(GAIN_RANGE[1])) + 1)][::-1]
        up = [c for c in up if c > 1.0]
        down = [GAIN_RANGE[0] * 2.0**k for k in range(int(math.log2(1.0 / GAIN_RANGE[0])) + 1)][::-1]
        down = [c for c in down if c < 1.0]
        delays = [0] + [2**k for k in range(int(math.log2(self.max_delay)) + 1)]
        with worker_pool() as pool:  # the three walks at once: their runs are C with the GIL released
            f_up = pool.submit(walk, up, lambda c: self.amplitude_at(c, 0), lambda c: self.holds_at(c, 0))
            f_down = pool.submit(walk, down, lambda c: self.amplitude_at(c, 0), lambda c: self.holds_at(c, 0))
            f_delay = pool.submit(walk, delays, lambda d: self.amplitude_at(1.0, int(d)),
                                  lambda d: self.holds_at(1.0, int(d)))  # fmt: skip
            a_up, a_down, a_delay = f_up.result(), f_down.result(), f_delay.result()
        gain = [[c, a] for c, a in zip(down, a_down)][::-1] + [[c, a] for c, a in zip(up, a_up)]
        return {"cycle_amplitude_vs_gain": gain,
                "cycle_amplitude_vs_delay": [[d * self.ts, a] for d, a in zip(delays, a_delay)],
                "cycle_amplitude_bound": self.bound}  # fmt: skip

    def _bisect(self, good, bad, f, integer=False):
        while (bad - good > 1) if integer else (max(good, bad) / min(good, bad) > GAIN_RESOLUTION):
            mid = (good + bad) // 2 if integer else math.sqrt(good * bad)
            if f(mid):
                good = mid
            else:
                bad = mid
        return good, bad

    def gain(self, upper: bool):
        """``(last holding, first failing)`` factor above (``upper``) or below 1; None when the
        loop holds over the whole of :data:`GAIN_RANGE` on that side."""
        f = lambda c: self.holds_at(c, 0)  # noqa: E731
        good = 1.0
        limit = GAIN_RANGE[1] if upper else GAIN_RANGE[0]
        while True:
            nxt = good * 2.0 if upper else good / 2.0
            nxt = min(nxt, limit) if upper else max(nxt, limit)
            if not f(nxt):
                return self._bisect(good, nxt, f)
            if nxt == limit:
                return None
            good = nxt

    def delay(self):
        """``(largest holding, smallest failing)`` extra delay in samples; None when the loop
        holds up to the delay buffer."""
        f = lambda d: self.holds_at(1.0, int(d))  # noqa: E731
        good, nxt = 0, 1
        while True:
            if not f(nxt):
                return self._bisect(good, nxt, f, integer=True)
            if nxt >= self.max_delay:
                return None
            good, nxt = nxt, min(2 * nxt, self.max_delay)

    def all(self) -> dict:
        """The three margins, searched in parallel; JSON-ready.  The nominal point (gain 1, no extra
        delay) is judged first: where it does not hold, there is no margin to search from -- the
        gain margins are 1 and the delay margin 0, without brackets (``nominal_holds`` false)."""
        common = {"basis": self.basis, "gain_range": list(GAIN_RANGE), "max_delay_samples": self.max_delay}
        if not self.holds_at(1.0, 0):
            return {"gain_margin_measured_upper": 1.0, "gain_margin_measured_lower": 1.0, "delay_margin_measured_s": 0.0,
                    "bracket_upper": None, "bracket_lower": None, "bracket_delay_samples": None,
                    "nominal_holds": False, **common}  # fmt: skip
        with worker_pool() as pool:
            up, lo, dl = pool.submit(self.gain, True), pool.submit(self.gain, False), pool.submit(self.delay)
            up, lo, dl = up.result(), lo.result(), dl.result()

        def mid(b):
            return None if b is None else math.sqrt(b[0] * b[1])

        return {
            "gain_margin_measured_upper": mid(up),
            "gain_margin_measured_lower": mid(lo),
            "delay_margin_measured_s": None if dl is None else dl[0] * self.ts,
            "bracket_upper": list(up) if up else None,
            "bracket_lower": list(lo) if lo else None,
            "bracket_delay_samples": list(dl) if dl else None,
            "nominal_holds": True,
            **common,
        }


def nominal_margins(battery: Battery) -> MarginSearch:
    """The search on the battery's nominal world (module docstring)."""

    def holds_at(c, d):
        world = {"input_gain": c, "delay_samples": d}
        return all(battery.holds([job()]) for job in battery.initial_error_jobs(world=world))  # stops at a failure

    def amplitude_at(c, d):
        runs = [job() for job in battery.initial_error_jobs(world={"input_gain": c, "delay_samples": d})]
        return None if any(r.kind in FAILED for r in runs) else max(r.amplitude for r in runs)

    basis = ("the generated step on the nominal plant, every [check] initial error with the actuator limits: "
             f"holds = settles, or keeps a steady |e1| within the cycle bound, {battery.cycle_basis}")  # fmt: skip
    return MarginSearch(holds_at, basis, battery.ts, battery.loop.scenario.max_delay, amplitude_at,
                        battery.cycle_accept)  # fmt: skip


def region_of_attraction(battery: Battery, scales=ROA_SCALES) -> dict:
    """The largest box of initial errors |e1| <= s a, |e2| <= s b -- (a, b) the extent of the
    ``[check]`` initial errors, s in ``scales``, at most ``[limits] input_max`` -- from whose grid
    (its 8 corners and edge midpoints) every run holds (settles, or keeps a steady |e1| within the
    cycle bound), the scales tried in increasing order until the first that fails; JSON-ready."""
    errs = battery.spec.check.initial_errors
    a, b = max(abs(e[0]) for e in errs), max(abs(e[1]) for e in errs)
    limit = battery.spec.limits.input_max
    tried, largest, failing = [], None, None
    for s in scales:
        if max(s * a, s * b) > limit:
            break
        grid = {(i * s * a, j * s * b) for i in (-1, 0, 1) for j in (-1, 0, 1)} - {(0.0, 0.0)}
        jobs = [battery.initial_error_job(e0) for e0 in sorted(grid)]
        with worker_pool() as pool:
            runs = list(pool.map(lambda j: j(), jobs))
        ok = battery.holds(runs)
        tried.append({"scale": s, "e1_max": s * a, "e2_max": s * b, "holds": ok,
                      "failing": [r.label for r in runs if battery.verdict(r) == "fails"]})  # fmt: skip
        if not ok:
            failing = s
            break
        largest = s
    return {
        "e1_max": None if largest is None else largest * a, "e2_max": None if largest is None else largest * b,
        "scale": largest, "first_failing_scale": failing, "box_extent": [a, b], "tried": tried,
        "basis": ("boxes |e1| <= s*a, |e2| <= s*b, (a, b) the extent of [check] initial_errors, each run on the 3 x 3 "
                  "grid of the box (the origin left out) with the actuator limits, [check] duration; holds = settles "
                  f"or keeps a steady |e1| within {battery.cycle_basis}; scales {scales[0]:g}..{scales[-1]:g} "
                  "doubling, capped by [limits] input_max"),
    }  # fmt: skip


def settling_tolerance(spec: Spec) -> float:
    """[simulation] settling_band, else 2 % of max |x_d| over the run (1e-3 for x_d = 0)."""
    sim = spec.simulation
    if sim.settling_band is not None:
        return sim.settling_band
    t = np.linspace(0.0, sim.duration, 2001)
    xd = sp.lambdify(sim.t, sim.reference, "numpy")(t)
    return 0.02 * float(np.max(np.abs(np.broadcast_to(xd, t.shape)))) or 1e-3


def scenario_margins(spec: Spec, loop: Loop | None = None) -> MarginSearch:
    """The search on the spec's own ``[simulation]`` world (the rig model and its sensing path)."""
    loop = loop or Loop(spec)
    sim = spec.simulation
    duration = sim.estimator_off_at if sim.estimator_off_at is not None else sim.duration
    n = loop.samples(duration)
    tol = settling_tolerance(spec)

    def amplitude_at(c, d):
        log = loop.run(n, cols=(PLANT_ERROR, "fault"), world={"input_gain": c, "delay_samples": d,
                                                                "abort_e1": 1e3 * tol + 1.0})  # fmt: skip
        if len(log) < n or not np.all(np.isfinite(log)) or np.any(log[:, 1] != 0):  # a fault: no u computed
            return None
        return float(np.max(np.abs(log[-max(1, n // 10) :, 0])))

    def holds_at(c, d):
        a = amplitude_at(c, d)
        return a is not None and a <= tol

    basis = (f"the [simulation] scenario on the {sim.plant_model} plant with its sensing path, estimator on, "
             f"{duration:g} s: holds = |e1| over the last tenth within {tol:g}")  # fmt: skip
    return MarginSearch(holds_at, basis, spec.sample_time, loop.scenario.max_delay, amplitude_at, tol)
