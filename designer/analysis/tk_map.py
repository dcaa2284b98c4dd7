"""The estimator's (T, k) trade-off, measured: the map and the paper's claims of Section IV.A.

Each design point (T, k) is judged by

``error_paper``
    ``max |E(j w)|`` over the disturbance frequencies, ``E = 1 - Gf`` -- the estimation error
    per unit w of (22)/(25), which assumes (10), i.e. that the loop is sliding;
``error_loop``
    the same for the linearised closed loop, ``max |w~/w (j w)|`` -- what the estimator really
    leaves of w when (10) is not assumed;
``un_peak``
    peak ``|u_n(t)|`` of the linearised loop from ``sigma(0) = sigma0`` (e2(0) = 0, estimator at
    rest, w = 0) -- the transient of u_n "if sigma is not small"; ``inf`` when the loop is
    unstable (it has no transient: it diverges);
``stable``
    the linearised loop is Hurwitz and its forward-Euler step at Ts is stable;
``bandwidth``
    the -3 dB bandwidth of Gf.

The claims, checked on a grid of (T, k) around the spec's design and, locally, at the design:

* **T**: "a smaller T implies a smaller estimation error but a larger magnitude of the transient
  of u_n" (after (23) and (26));
* **k**: "this magnitude can be reduced by increasing the value of k" (after (26)), with what
  that costs in bandwidth and error;
* **filter**: "u_n can estimate high-frequency signals with a small magnitude of the transient,
  unlike filter (21)" -- the transient of (24) against that of (21) at the *same* estimation
  error at the disturbance frequency.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import sympy as sp
from scipy.optimize import brentq

from ..model import build_model
from ..symbolic.filters import s
from ..util.numbers import number
from . import response
from .margins import freqresp
from .transfer import SymbolicLoop, operating_point

LOCAL = 1.25  # the local claims compare T/1.25, T, 1.25 T (and the same for k)


@dataclasses.dataclass
class Point:
    T: float
    k: float | None
    stable: bool
    error_paper: float
    error_loop: float
    un_peak: float
    bandwidth: float

    def as_dict(self):
        return dataclasses.asdict(self)


class Evaluator:
    """Evaluates design points (T, k) of one spec quickly: the loop's Jacobian and Gf are
    derived once, symbolically, and re-evaluated numerically at each point."""

    def __init__(self, model, freqs, sigma0, loop: SymbolicLoop | None = None):
        self.model = model
        filt = model.parts.record.filter
        self.filt = filt
        #: the spec's own filter, at its numbers (:class:`designer.laws.EstimatorFilter`)
        self.design = model.law.estimator_filter(model.spec.gains)
        self.T, self.k = filt.T, filt.k
        self.order = filt.order
        self.loop = loop or SymbolicLoop(model, operating_point(model))
        self.freqs = np.asarray(freqs, dtype=float)
        self.sigma0 = float(sigma0)
        params = [p.symbol for p in model.params]
        self.params = params
        num, den = filt.num_den()
        self._num = sp.lambdify(params, sp.Poly(num, s).all_coeffs(), modules="numpy")
        self._den = sp.lambdify(params, sp.Poly(den, s).all_coeffs(), modules="numpy")
        self.ts = model.spec.sample_time

    def values(self, T, k=None):
        v = dict(self.model.param_values)
        v[self.T] = float(T)
        if self.k is not None and k is not None:
            v[self.k] = float(k)
        return v

    def gf_coeffs(self, vals):
        args = [float(vals[p]) for p in self.params]
        return (np.array(self._num(*args), dtype=float).ravel(), np.array(self._den(*args), dtype=float).ravel())

    def point(self, T, k=None) -> Point:
        vals = self.values(T, k)
        num, den = self.gf_coeffs(vals)
        jw = 1j * self.freqs
        E = 1.0 - np.polyval(num, jw) / np.polyval(den, jw)
        err_paper = float(np.max(np.abs(E)))
        L = self.loop.at(vals)
        lam = L.poles()
        rad = max(abs(1.0 + self.ts * lam))
        stable = bool(np.all(lam.real < 0) and rad < 1.0)
        if stable:
            err_loop = float(np.max(np.abs(freqresp(L.estimation_error(), self.freqs))))
            peak = response.peak(L.A, L.out["u_n"], L.x0_sigma(self.sigma0))[0]
        else:
            err_loop, peak = math.inf, math.inf
        bw = response.bandwidth(ct.tf(num, den))
        return Point(float(T), None if k is None else float(k), stable, err_paper, err_loop, float(peak), bw)


def default_grid(model, points: int | None = None):
    """``(T values, k values)`` of the map: ``[analysis] grid_T``/``grid_k``/``grid_points`` or
    T in [T/10, 10 T] and k in [min(0.2, k/2), max(5, 2k)], logarithmic, the design's own T and
    k included."""
    a = model.spec.analysis
    design = model.law.estimator_filter(model.spec.gains)
    n = points or a.grid_points
    T0, k0 = design.T, design.k
    lo, hi = a.grid_T or (T0 / 10.0, T0 * 10.0)
    Ts = _with(np.logspace(math.log10(lo), math.log10(hi), n), T0, lo, hi)
    ks = None
    if design.order == 2:
        klo, khi = a.grid_k or (min(0.2, k0 / 2.0), max(5.0, 2.0 * k0))
        ks = _with(np.logspace(math.log10(klo), math.log10(khi), n), k0, klo, khi)
    return Ts, ks


def _with(arr, x, lo, hi):
    vals = list(arr)
    if lo <= x <= hi and not any(math.isclose(x, v, rel_tol=1e-9) for v in vals):
        vals.append(x)
    return sorted(float(v) for v in vals)


def pareto(points, key):
    """Indices of the stable points not dominated in (``key``, un_peak): no other stable point is
    at least as good in both and better in one."""
    cand = [(i, getattr(p, key), p.un_peak) for i, p in enumerate(points) if p.stable]
    front = []
    for i, e, u in cand:
        dominated = any((e2 <= e and u2 <= u) and (e2 < e or u2 < u) for j, e2, u2 in cand if j != i)
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i].un_peak)


def sweep(ev: Evaluator, Ts, ks) -> dict:
    """Every grid point, and the Pareto fronts for the paper's and the loop's error."""
    pts = []
    for T in Ts:
        for k in ks if ks is not None else [None]:
            pts.append(ev.point(T, k))
    design = ev.point(ev.design.T, ev.design.k)
    return {
        "T": list(Ts),
        "k": list(ks) if ks is not None else None,
        "points": [p.as_dict() for p in pts],
        "pareto_paper": pareto(pts, "error_paper"),
        "pareto_loop": pareto(pts, "error_loop"),
        "design": design.as_dict(),
        "n_unstable": sum(not p.stable for p in pts),
        "_points": pts,
    }


# --------------------------------------------------------------------------- the claims
def _fmt(x):
    return number(x, ".3g")


def _steps(grid, along):
    """Adjacent pairs along ``along`` ("T" or "k") of a sweep's points: (smaller, larger)."""
    pts = grid["_points"]
    Ts, ks = grid["T"], grid["k"] or [None]
    idx = {(p.T, p.k): p for p in pts}
    out = []
    if along == "T":
        for k in ks:
            for a, b in zip(Ts, Ts[1:]):
                out.append((idx[(a, k)], idx[(b, k)]))
    else:
        for T in Ts:
            for a, b in zip(ks, ks[1:]):
                out.append((idx[(T, a)], idx[(T, b)]))
    return out


def _where(pairs, along):
    """Compact description of where (in the other coordinate) a set of failing steps lies."""
    if not pairs:
        return "nowhere"
    other = "k" if along == "T" else "T"
    groups = {}
    for lo, hi in pairs:
        key = lo.k if along == "T" else lo.T
        groups.setdefault(key, []).append((getattr(lo, along), getattr(hi, along)))
    parts = []
    for key in sorted(groups, key=lambda x: (x is None, x)):
        spans = groups[key]
        a, b = min(x for x, _ in spans), max(y for _, y in spans)
        head = f"{other} = {_fmt(key)}: " if key is not None else ""
        parts.append(f"{head}{along} in [{_fmt(a)}, {_fmt(b)}] ({len(spans)} step{'s' if len(spans) > 1 else ''})")
    if len(parts) > 4:
        parts = parts[:4] + [f"... ({len(parts) - 4} more)"]
    return "; ".join(parts)


def claim_T(ev: Evaluator, grid: dict) -> dict:
    """Claim T: a smaller T gives a smaller estimation error and a larger u_n transient."""
    T0, k0 = ev.design.T, ev.design.k
    lo, mid, hi = ev.point(T0 / LOCAL, k0), ev.point(T0, k0), ev.point(T0 * LOCAL, k0)
    if not mid.stable:
        return _unstable("T")
    err_ok = lo.error_loop < mid.error_loop < hi.error_loop
    err_paper_ok = lo.error_paper < mid.error_paper < hi.error_paper
    tr_ok = lo.stable and mid.stable and hi.stable and lo.un_peak > mid.un_peak > hi.un_peak
    steps = _steps(grid, "T")
    cls = {"holds": [], "error": [], "transient": [], "unstable": []}
    for a, b in steps:  # a has the smaller T
        if not (a.stable and b.stable):
            cls["unstable"].append((a, b))
            continue
        e = a.error_loop < b.error_loop
        t = a.un_peak > b.un_peak
        if e and t:
            cls["holds"].append((a, b))
        if not e:
            cls["error"].append((a, b))
        if not t:
            cls["transient"].append((a, b))
    return _claim_result(
        "T", "a smaller T gives a smaller estimation error and a larger u_n transient",
        err_ok and tr_ok, err_paper_ok, (lo, mid, hi), "T", cls, steps,
    )  # fmt: skip


def claim_k(ev: Evaluator, grid: dict) -> dict:
    """Claim k: a larger k gives a smaller u_n transient (and what it costs)."""
    if ev.order != 2:
        return {"id": "k", "applicable": False, "holds_at_design": None,
                "message": "filter (21) has no damping k"}  # fmt: skip
    T0, k0 = ev.design.T, ev.design.k
    lo, mid, hi = ev.point(T0, k0 / LOCAL), ev.point(T0, k0), ev.point(T0, k0 * LOCAL)
    if not mid.stable:
        return _unstable("k")
    tr_ok = lo.stable and mid.stable and hi.stable and lo.un_peak > mid.un_peak > hi.un_peak
    steps = _steps(grid, "k")
    cls = {"holds": [], "transient": [], "unstable": []}
    for a, b in steps:  # b has the larger k
        if not (a.stable and b.stable):
            cls["unstable"].append((a, b))
        elif b.un_peak < a.un_peak:
            cls["holds"].append((a, b))
        else:
            cls["transient"].append((a, b))
    res = _claim_result("k", "a larger k gives a smaller u_n transient", tr_ok, None, (lo, mid, hi), "k", cls, steps)
    res["cost"] = {
        "k_factor": LOCAL,
        "bandwidth_ratio": hi.bandwidth / mid.bandwidth,
        "error_paper_ratio": hi.error_paper / mid.error_paper,
        "error_loop_ratio": hi.error_loop / mid.error_loop if math.isfinite(mid.error_loop) else math.nan,
        "un_peak_ratio": hi.un_peak / mid.un_peak if math.isfinite(mid.un_peak) else math.nan,
    }
    c = res["cost"]
    res["message"] += (
        f"; cost of k x{LOCAL:g} at the design: bandwidth x{c['bandwidth_ratio']:.3g}, estimation error "
        f"x{c['error_loop_ratio']:.3g} (loop) / x{c['error_paper_ratio']:.3g} (paper's E), u_n peak x{c['un_peak_ratio']:.3g}"
    )
    eq = _equal_error(ev, T0, k0 * LOCAL, mid.error_paper)
    if eq is not None:
        c["equal_error_T"] = eq.T
        c["equal_error_un_peak_ratio"] = eq.un_peak / mid.un_peak if math.isfinite(mid.un_peak) else math.nan
        res["message"] += (
            f"; at equal estimation error (T retuned to {_fmt(eq.T)}) k x{LOCAL:g} changes the u_n peak "
            f"x{c['equal_error_un_peak_ratio']:.3g}"
        )
    return res


def _equal_error(ev, T0, k, target):
    """The point with damping ``k`` whose paper's error equals ``target`` (T retuned), or None."""
    def f(logT):
        return ev.point(math.exp(logT), k).error_paper - target

    lo, hi = math.log(T0 / 20.0), math.log(T0 * 20.0)
    try:
        if f(lo) * f(hi) >= 0:
            return None
        return ev.point(math.exp(brentq(f, lo, hi, xtol=1e-10)), k)
    except ValueError:
        return None


def _unstable(cid):
    return {"id": cid, "applicable": False, "holds_at_design": None,
            "message": "the linearised loop is unstable at the design (see (m)): u_n has no bounded transient to "
                       "trade against the estimation error"}  # fmt: skip


def _claim_result(cid, text, holds, paper_holds, local, along, cls, steps):
    lo, mid, hi = local
    n = len(steps)
    arrow = f"{along} = {_fmt(getattr(lo, along))} / {_fmt(getattr(mid, along))} / {_fmt(getattr(hi, along))}"
    local_txt = (
        f"at the design ({arrow}): loop error {_fmt(lo.error_loop)} / {_fmt(mid.error_loop)} / {_fmt(hi.error_loop)}, "
        f"paper's |E| {_fmt(lo.error_paper)} / {_fmt(mid.error_paper)} / {_fmt(hi.error_paper)}, "
        f"u_n peak {_fmt(lo.un_peak)} / {_fmt(mid.un_peak)} / {_fmt(hi.un_peak)}"
    )
    grid_txt = f"on the grid it holds on {len(cls['holds'])} of {n} steps"
    if cls.get("error"):
        grid_txt += f"; the error does not shrink with {along} where {_where(cls['error'], along)}"
    if cls.get("transient"):
        word = "grow" if cid == "T" else "shrink"
        grid_txt += f"; the transient does not {word} where {_where(cls['transient'], along)}"
    if cls.get("unstable"):
        grid_txt += f"; the linearised loop is unstable at one end where {_where(cls['unstable'], along)}"
    msg = f"{'HOLDS' if holds else 'DOES NOT HOLD'} {local_txt}; {grid_txt}"
    return {
        "id": cid,
        "claim": text,
        "applicable": True,
        "holds_at_design": bool(holds),
        "paper_error_holds_at_design": paper_holds,
        "local": [p.as_dict() for p in local],
        "grid_steps": n,
        "grid_counts": {k: len(v) for k, v in cls.items()},
        "message": msg,
    }


def claim_filter(model, ev: Evaluator) -> dict:
    """Claim filter: at equal estimation error at the disturbance frequencies, (24) has the
    smaller u_n transient than (21).  The spec's filter is compared with the other one, tuned
    to the same ``error_paper``: for an order-2 spec, (21) with the matching T; for an order-1
    spec, (24) with k = 1 (critically damped) and the matching T."""
    design = ev.design
    mine = ev.point(design.T, design.k)
    if not mine.stable:
        return _unstable("filter")
    other_order = 1 if design.order == 2 else 2
    k_other = None if other_order == 1 else 1.0
    spec2 = dataclasses.replace(model.spec, gains=dict(model.spec.gains, order=other_order, k=k_other))
    other_model = build_model(spec2)
    ev2 = Evaluator(other_model, ev.freqs, ev.sigma0)
    target = mine.error_paper

    def f(logT):
        return ev2.point(math.exp(logT), k_other).error_paper - target

    if target >= 1.0 and design.order == 2:
        return {"id": "filter", "claim": "at equal estimation error, filter (24) has a smaller u_n transient than (21)",
                "applicable": True, "holds_at_design": False, "filter_24": mine.as_dict(), "filter_21": None,
                "message": f"DOES NOT HOLD: at the disturbance frequencies (24) has |E| = {_fmt(target)} >= 1 -- "
                           "w_hat is no estimate there, the error is at least w itself -- while (21) keeps |E| < 1 "
                           "at every T"}  # fmt: skip
    lo, hi = math.log(design.T * 1e-3), math.log(design.T * 1e3)
    if not (target < 1.0 and f(lo) < 0 < f(hi)):
        return {"id": "filter", "applicable": False, "holds_at_design": None,
                "message": f"no {'(21)' if other_order == 1 else '(24)'} filter reaches the design's estimation "
                           f"error {_fmt(target)} at the disturbance frequencies"}  # fmt: skip
    T2 = math.exp(brentq(f, lo, hi, xtol=1e-12))
    theirs = ev2.point(T2, k_other)
    ours_24 = design.order == 2
    p24, p21 = (mine, theirs) if ours_24 else (theirs, mine)
    holds = p24.stable and (not p21.stable or p24.un_peak < p21.un_peak)
    eq24 = f"(24) T = {_fmt(p24.T)}, k = {_fmt(p24.k)}"
    eq21 = f"(21) T = {_fmt(p21.T)}"
    msg = (
        f"{'HOLDS' if holds else 'DOES NOT HOLD'}: at the same paper's |E| = {_fmt(target)}, {eq24} has u_n peak "
        f"{_fmt(p24.un_peak)} and loop error {_fmt(p24.error_loop)}; {eq21} has u_n peak {_fmt(p21.un_peak)} and "
        f"loop error {_fmt(p21.error_loop)}"
    )
    return {"id": "filter", "claim": "at equal estimation error, filter (24) has a smaller u_n transient than (21)",
            "applicable": True, "holds_at_design": bool(holds), "filter_24": p24.as_dict(), "filter_21": p21.as_dict(),
            "message": msg}  # fmt: skip
