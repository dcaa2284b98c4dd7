"""Where ``designer tune`` searches each law's gains: the documented bounds of every gain.

A law's gains are searched in log space within ``[start / span, start * span]`` (``[tune] span``,
default 10: a decade either side of where the law starts), clipped to the open interval its
:class:`~designer.laws.Gain` declares (``alpha`` of FTSMC in (0, 1), ``gamma`` of CFTC in (1, 2),
...) less :data:`EDGE` of that interval's width, and to the range every gain has
(:data:`~designer.laws.base.GAIN_MIN`, :data:`~designer.laws.base.GAIN_MAX`).  ``start`` is the
gain the comparison would run: the spec's own for the spec's law, else ``[simulation.compare]``
or the law's Section V defaults (:func:`designer.sim.variants`).  A custom law's gains are
searched the same way on their magnitude, keeping the sign the spec gave (it is structural: the
proofs rely on it); a gain of 0 stays 0.

NTSM+UDE's surface exponent p/q is structural (a compiled library per pair): it is searched over
:data:`PQ_PAIRS`, the admissible odd pairs with 1 < p/q < 2 and q <= 7 (one pair per ratio),
plus the spec's own.  The filter order and the estimator are the variant's and stay as they are.

Where the spec declares a sensing path (``[differentiator]``), every law's search also takes the
differentiator's speed: the key :data:`designer.laws.differentiator.TUNED` names (Levant's L, the
high-gain observer's eps), the same decade either side of the spec's value, eps kept above the
smallest value its forward-Euler step admits (plus :data:`EDGE`) and at most
:data:`~designer.spec.load.MAX_EPS_SAMPLES` Ts.  In a candidate's gains it is the entry
``differentiator.<key>`` (:data:`SENSING`); the law's own calls never see it (:meth:`Space.law_gains`),
and ``designer tune`` writes it back into the spec's ``[differentiator]``.

Every searched value is rounded to :data:`SIGNIFICANT` significant digits before it is
measured, so the gains written back are exactly the gains measured.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from math import gcd

from ..laws import LAWS
from ..laws.base import GAIN_MAX, GAIN_MIN
from ..laws.differentiator import TUNED, tuned_floor
from ..spec.load import MAX_EPS_SAMPLES

__all__ = ["EDGE", "PQ_PAIRS", "SENSING", "SIGNIFICANT", "Axis", "Space", "pq_of", "rounded", "space_of", "with_pq"]

#: the prefix of a searched [differentiator] key in a candidate's gains ("differentiator.L")
SENSING = "differentiator."
#: significant digits of every searched gain (0.1 % steps: finer than any tuning needs)
SIGNIFICANT = 4
#: a bounded gain keeps this share of its interval's width away from each open end
EDGE = 1e-3
#: the admissible terminal surfaces: odd p, q, 1 < p/q < 2, q <= 7, one pair per ratio (each is a
#: compiled library of its own: 5/3, 7/5, 9/5, 9/7, 11/7, 13/7 span p/q from 1.29 to 1.86)
PQ_PAIRS = tuple(sorted({(p // gcd(p, q), q // gcd(p, q)) for q in range(3, 8, 2) for p in range(q + 2, 2 * q, 2)},
                        key=lambda pq: pq[0] / pq[1]))  # fmt: skip


def pq_of(law: str, gains: dict) -> tuple[int, int]:
    """``(p, q)`` of NTSM+UDE ``gains``, read through the law's gain record."""
    rec = LAWS[law].gain_record(gains)
    return rec.p, rec.q


def with_pq(law: str, gains: dict, p: int, q: int) -> dict:
    """``gains`` with the surface exponents ``p``, ``q`` (through the law's gain record)."""
    return dataclasses.asdict(dataclasses.replace(LAWS[law].gain_record(gains), p=p, q=q))


def rounded(x: float) -> float:
    """``x`` to :data:`SIGNIFICANT` significant digits."""
    return float(f"{x:.{SIGNIFICANT}g}")


@dataclass(frozen=True)
class Axis:
    """One searched gain: its name (in a candidate's gains), the bounds of its magnitude, log or
    linear, its start, its sign and the run-time parameter of the loop that sets it (``param``;
    default: the name itself)."""

    name: str
    lo: float
    hi: float
    log: bool
    start: float
    sign: float = 1.0
    param: str = ""

    @property
    def runtime_name(self) -> str:
        """The loop's run-time parameter this axis sets."""
        return self.param or self.name

    def value(self, x: float) -> float:
        """The gain for the searched magnitude ``x`` (rounded, within the bounds)."""
        return self.sign * min(max(rounded(x), self.lo), self.hi)

    def as_dict(self) -> dict:
        """The axis as JSON: the signed gain's bounds (lo < hi whatever the sign), log and start."""
        return {"lo": self.sign * self.lo if self.sign > 0 else self.sign * self.hi,
                "hi": self.sign * self.hi if self.sign > 0 else self.sign * self.lo,
                "log": self.log, "start": self.start}  # fmt: skip


@dataclass(frozen=True)
class Space:
    """A law's search space: the variant, its law, the starting gains (as the law's ``parse``
    gives them), the searched axes and, for NTSM+UDE, the surface exponents."""

    variant: str
    law: str
    start: dict
    axes: tuple
    pq: tuple = ()  # (p, q) pairs; empty when p/q is not searched
    fixed: dict = field(default_factory=dict)

    def law_gains(self, gains: dict) -> dict:
        """``gains`` without the searched [differentiator] keys: what the law's own calls take."""
        return {k: v for k, v in gains.items() if not k.startswith(SENSING)}

    def sensing(self, gains: dict) -> dict:
        """The searched [differentiator] keys of ``gains``, by their key in that table (``{"L": 12.0}``)."""
        return {k[len(SENSING):]: v for k, v in gains.items() if k.startswith(SENSING)}

    def structure(self, gains: dict) -> str:
        """The key of the compiled loop a candidate runs on (``"5/3"``; ``""`` when the law has one)."""
        return "{}/{}".format(*pq_of(self.law, self.law_gains(gains))) if self.pq else ""

    def structures(self) -> list[str]:
        """Every structure a candidate may need."""
        return [f"{p}/{q}" for p, q in self.pq] if self.pq else [""]

    def distributions(self) -> dict:
        """Optuna's distributions of the search (built here so the sampler sees one fixed space)."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution

        out = {a.name: FloatDistribution(a.lo, a.hi, log=a.log) for a in self.axes}
        if self.pq:
            out["p/q"] = CategoricalDistribution([f"{p}/{q}" for p, q in self.pq])
        return out

    def start_params(self) -> dict:
        """The starting gains as a point of :meth:`distributions` (the first evaluation)."""
        out = {a.name: abs(a.start) for a in self.axes}
        if self.pq:
            out["p/q"] = self.structure(self.start)
        return out

    def gains(self, params: dict) -> dict:
        """The law's gains (as ``parse`` gives them) at the search point ``params``."""
        g = dict(self.start)
        for a in self.axes:
            g[a.name] = a.value(params[a.name])
        if self.pq:
            p, q = (int(v) for v in params["p/q"].split("/"))
            g = {**with_pq(self.law, self.law_gains(g), p, q), **{k: v for k, v in g.items() if k.startswith(SENSING)}}
        return g

    def searched(self, gains: dict) -> dict:
        """The searched gains of ``gains`` (and p, q where they are searched)."""
        out = {a.name: gains[a.name] for a in self.axes}
        if self.pq:
            out.update(zip(("p", "q"), pq_of(self.law, self.law_gains(gains))))
        return out

    def runtime(self, gains: dict) -> dict:
        """The run-time parameters of the law's loop that set ``gains``."""
        return {a.runtime_name: float(gains[a.name]) for a in self.axes}


def _bounds(decl, start: float, span: float):
    """``(lo, hi, log)`` of a gain's magnitude around ``|start|``, or None when nothing is left."""
    mag = abs(start)
    lo, hi = mag / span, mag * span
    if decl is not None and decl.lo is not None and decl.hi is not None:
        width = decl.hi - decl.lo
        lo, hi = max(lo, decl.lo + EDGE * width), min(hi, decl.hi - EDGE * width)
    elif decl is not None and decl.lo is not None:
        lo = max(lo, decl.lo + EDGE * mag)
    elif decl is not None and decl.hi is not None:
        hi = min(hi, decl.hi - EDGE * mag)
    lo, hi = max(lo, GAIN_MIN), min(hi, GAIN_MAX)
    if not lo < hi:
        return None
    return lo, hi, lo > 0


def space_of(variant: str, spec, span: float) -> Space:
    """The search space of ``variant`` (a variant key of the comparison, or the spec's own law)
    whose starting gains are ``spec.gains`` (the variant's spec, :func:`designer.sim.variants`)."""
    law = LAWS[spec.law]
    start = dict(spec.gains)
    axes = []
    if spec.law == "custom":
        for name, _sign in law.gain_record(start).definition.gains:
            v = float(start[name])
            b = _bounds(None, v, span) if v != 0.0 else None
            if b is not None:
                axes.append(Axis(name, b[0], b[1], b[2], v, math.copysign(1.0, v)))
    else:
        run_time = law.symbols(start)  # the gains that are run-time parameters at this structure
        for decl in law.gains:
            if decl.name not in run_time or start.get(decl.name) is None:
                continue
            v = float(start[decl.name])
            b = _bounds(decl, v, span)
            if b is not None:
                axes.append(Axis(decl.name, b[0], b[1], b[2], v, 1.0 if v > 0 else -1.0))
    pq = ()
    if spec.law == "ntsm_ude":
        p, q = pq_of(spec.law, start)
        own = (p // gcd(p, q), q // gcd(p, q))  # an unreduced pair (15/9) is searched as its ratio
        pq = tuple(sorted(set(PQ_PAIRS) | {own}, key=lambda r: r[0] / r[1]))
        start = with_pq(spec.law, start, *own)
    sensing = _sensing_axis(spec, span)
    if sensing is not None:
        axes.append(sensing)
        start[sensing.name] = sensing.start
    return Space(variant, spec.law, start, tuple(axes), pq)


def _sensing_axis(spec, span: float) -> Axis | None:
    """The axis of the [differentiator]'s :data:`~designer.laws.differentiator.TUNED` key, or None
    without a sensing path (or when its range leaves nothing to search)."""
    dif = spec.differentiator
    if dif is None:
        return None
    key = TUNED[dif.kind]
    v = float(dif.values[key])
    lo, hi = v / span, v * span
    floor = tuned_floor(dif.kind, dif.values, spec.sample_time)
    if floor > 0:
        lo = max(lo, floor * (1.0 + EDGE))
    if key == "eps":
        hi = min(hi, MAX_EPS_SAMPLES * spec.sample_time)
    lo, hi = max(lo, GAIN_MIN), min(hi, GAIN_MAX)
    if not lo < hi:
        return None
    return Axis(SENSING + key, lo, hi, True, v, 1.0, f"dif_{key}")
