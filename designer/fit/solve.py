"""Output-error least squares with bounds, the confidence intervals and what the data can separate.

The unknowns are fitted in a transformed coordinate z (:class:`Unknown`): z = ln v for a value
whose bounds keep one sign (the default (0, inf) of a positive parameter: a decade is a step
of the same size wherever it lies, and the bound is never crossed), z = v/scale otherwise.
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds in z) minimises the sum of
the squared residuals x_model - x_log; its Jacobian is a forward difference of relative step
:data:`DIFF_STEP`, its columns run at once in threads (each a C run of the replay).

At the optimum, with J the Jacobian in z, N samples and p unknowns:

* s^2 = |r|^2/(N - p) estimates the noise variance, Cov(z) = s^2 (J^T J)^-1;
* a direction v_j of the SVD J = U S V^T is *unresolved* when S_j <= :data:`RTOL` S_0 (the data
  do not depend on it at all) or s/S_j > :data:`MAX_DIRECTION_SE` (its standard error in z is
  above 1: a factor e either way for a log unknown, a whole scale for a linear one);
* an unknown whose squared weights on the unresolved directions sum above :data:`SHARE` is not
  identifiable; unknowns sharing an unresolved direction form a group.  A group of n unknowns
  with k unresolved directions determines n - k combinations of them; with exactly one, it is
  reported as prod v_i^w_i (log unknowns) with its interval, and one unknown of the group (the
  largest weight) carries it in the calibrated values while the others keep their spec values.
  No value of an unidentifiable unknown is reported as an estimate.

The identifiable unknowns (and the group carriers) are then fitted again with the rest held, and
their intervals are z +- t_{0.975, N-p} se(z), mapped back to values (asymmetric for log).
"""

from __future__ import annotations

import itertools
import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize, stats

from ..errors import SpecError

__all__ = ["CONFIDENCE", "DIFF_STEP", "FTOL", "MAX_DIRECTION_SE", "MAX_EVALUATIONS", "MAX_STARTS", "MAX_UNKNOWNS", "RTOL",
           "SHARE", "XTOL", "Unknown", "estimate"]

#: relative forward-difference step of the Jacobian, in z (a smooth replay: the open loop)
DIFF_STEP = 1e-6
#: a singular value below this fraction of the largest: a direction the data do not see at all
RTOL = 1e-7
#: a direction whose standard error in z exceeds this is not resolved by the data
MAX_DIRECTION_SE = 1.0
#: an unknown whose squared weights on the unresolved directions sum above this is not identifiable
SHARE = 0.05
#: the solver stops when a step changes the cost by less than FTOL of itself: far below 1/N, the
#: relative change one standard error of any unknown makes (N <= MAX_LOG_ROWS samples)
FTOL = 1e-10
#: ... or moves z by less than XTOL (relative), far below any standard error the noise allows
XTOL = 1e-8
#: residual evaluations (model runs) at most per least-squares solve, the Jacobian's included
MAX_EVALUATIONS = 400
#: the most unknowns of one fit
MAX_UNKNOWNS = 12
#: starting points at most (each a whole solve)
MAX_STARTS = 16
#: the confidence level of the reported intervals
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Unknown:
    """One fitted quantity: its start (the spec's value), its bounds in value and its coordinate
    (``"log"``: z = ln v, v > 0; ``"neglog"``: z = ln(-v), v < 0; ``"linear"``: z = v/scale)."""

    name: str
    start: float
    lo: float
    hi: float
    transform: str
    scale: float = 1.0

    def to_z(self, v: float) -> float:
        """The search coordinate of the value ``v`` (log of its magnitude, or ``v`` over its scale)."""
        if self.transform == "log":
            return math.log(v)
        if self.transform == "neglog":
            return math.log(-v)
        return v / self.scale

    def value(self, z: float) -> float:
        """The value at the search coordinate ``z`` (the inverse of :meth:`to_z`)."""
        if self.transform == "log":
            return math.exp(z)
        if self.transform == "neglog":
            return -math.exp(z)
        return z * self.scale

    def slope(self, z: float) -> float:
        """|dv/dz| at z (the delta method's factor for the standard error in value)."""
        return abs(self.value(z)) if self.transform in ("log", "neglog") else self.scale

    def z_bounds(self) -> tuple[float, float]:
        """The bounds in z (a value bound at 0 of a log unknown is -inf in z)."""
        if self.transform == "log":
            return (math.log(self.lo) if self.lo > 0 else -math.inf, math.log(self.hi) if math.isfinite(self.hi) else math.inf)
        if self.transform == "neglog":
            return (math.log(-self.hi) if self.hi < 0 else -math.inf, math.log(-self.lo) if math.isfinite(self.lo) else math.inf)
        return self.lo / self.scale, self.hi / self.scale

    def z_start(self) -> float:
        """The start in z, moved just inside the bounds (the solver needs a strictly feasible start)."""
        lo, hi = self.z_bounds()
        z = self.to_z(self.start) if self._representable(self.start) else (lo + hi) / 2
        width = (hi - lo) if math.isfinite(hi - lo) else max(1.0, abs(z))
        inset = 1e-6 * width
        return float(min(max(z, lo + inset), hi - inset))

    def _representable(self, v: float) -> bool:
        return v > 0 if self.transform == "log" else v < 0 if self.transform == "neglog" else True


def _jacobian(fun, z, lo, hi, threads, diff_step=DIFF_STEP):
    """Forward differences of ``fun`` at ``z`` (backward at an upper bound), the columns at once."""
    r0 = fun(z)
    steps = []
    for i in range(len(z)):
        h = diff_step * max(1.0, abs(z[i]))
        if z[i] + h > hi[i]:
            h = -h
        steps.append(h)

    def column(i):
        zi = np.array(z, dtype=float)
        zi[i] += steps[i]
        return (fun(zi) - r0) / steps[i]

    with ThreadPoolExecutor(max_workers=max(1, min(threads, len(z)))) as pool:
        cols = list(pool.map(column, range(len(z))))
    return np.column_stack(cols), r0


class _Counted:
    """The residual function in z with a count of its runs and the last value cached."""

    def __init__(self, residuals, unknowns, fixed):
        self.residuals, self.unknowns, self.fixed = residuals, unknowns, dict(fixed)
        self.runs = 0

    def values(self, z) -> dict:
        out = dict(self.fixed)
        out.update({u.name: u.value(float(zi)) for u, zi in zip(self.unknowns, z)})
        return out

    def __call__(self, z):
        self.runs += 1
        return self.residuals(self.values(z))


def _solve(residuals, unknowns, fixed, z0, threads, max_evaluations, diff_step):
    """One bounded least-squares solve from ``z0``; ``(z, r, J, runs, status)`` at the optimum."""
    f = _Counted(residuals, unknowns, fixed)
    lo = np.array([u.z_bounds()[0] for u in unknowns])
    hi = np.array([u.z_bounds()[1] for u in unknowns])
    cache = {}

    def fun(z):
        key = tuple(np.asarray(z, dtype=float))
        if key not in cache:
            cache.clear()  # one point at a time: the solver asks for the Jacobian where it just was
            cache[key] = f(np.asarray(z, dtype=float))
        return cache[key]

    def jac(z):
        J, _ = _jacobian(fun, np.asarray(z, dtype=float), lo, hi, threads, diff_step)
        return J

    per_jac = len(unknowns) + 1
    res = optimize.least_squares(fun, np.asarray(z0, dtype=float), jac=jac, bounds=(lo, hi), method="trf",
                                 x_scale=1.0, xtol=XTOL, ftol=FTOL, gtol=XTOL,
                                 max_nfev=max(1, max_evaluations // per_jac))  # fmt: skip
    J, r = _jacobian(fun, res.x, lo, hi, threads, diff_step)
    return res.x, r, J, f.runs, res.message


def _directions(J, r, dof, sigma=None):
    """The SVD of J and which of its directions the data resolve (module docstring)."""
    _, S, Vt = linalg.svd(J, full_matrices=False)
    s = sigma if sigma is not None else (math.sqrt(float(r @ r) / dof) if dof > 0 else math.inf)
    with np.errstate(divide="ignore"):
        se = np.where(S > 0, s / np.where(S > 0, S, 1.0), np.inf)
    smax = S[0] if len(S) and S[0] > 0 else 0.0
    unresolved = (S <= RTOL * smax) | (se > MAX_DIRECTION_SE) | (smax == 0.0)
    return S, Vt, se, unresolved, s


def _groups(Vt, unresolved, names):
    """The unidentifiable unknowns, grouped by the unresolved directions they share; for each
    group its members, its unresolved directions (rows of Vt) and its determined combination."""
    share = (Vt[unresolved] ** 2).sum(axis=0) if unresolved.any() else np.zeros(len(names))
    bad = [i for i in range(len(names)) if share[i] > SHARE]
    parent = {i: i for i in bad}

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i

    rows = np.flatnonzero(unresolved)
    for j in rows:
        members = [i for i in bad if Vt[j, i] ** 2 > SHARE / 5]
        for a, b in itertools.pairwise(members):
            parent[root(b)] = root(a)
    groups = {}
    for i in bad:
        groups.setdefault(root(i), []).append(i)
    out = []
    for members in groups.values():
        dirs = [j for j in rows if any(Vt[j, i] ** 2 > SHARE / 5 for i in members)]
        n = Vt[np.ix_(dirs, members)] if dirs else np.zeros((0, len(members)))
        determined = len(members) - np.linalg.matrix_rank(n, tol=1e-6) if len(dirs) else len(members)
        weights = None
        if determined == 1:
            _, _, vt = linalg.svd(n, full_matrices=True)
            w = vt[-1]
            w = w / w[np.argmax(np.abs(w))]
            # three significant digits: the singular vectors carry the Jacobian's difference error
            weights = {names[i]: float(f"{wi:.3g}") for i, wi in zip(members, w)}
        out.append({"members": members, "determined": int(determined), "weights": weights})
    return out, share


def estimate(residuals, unknowns: list[Unknown], fixed: dict | None = None, threads: int = 2, starts: int = 1,
             seed: int = 0, max_evaluations: int = MAX_EVALUATIONS, diff_step: float = DIFF_STEP,
             sigma: float | None = None) -> dict:
    """Fit ``unknowns`` (module docstring).

    Parameters
    ----------
    residuals : callable
        ``{name: value} -> numpy array`` of the residuals (finite), one per sample.
    unknowns : list of Unknown
    fixed : dict, optional
        Values every run takes besides the unknowns.
    threads : int
        Jacobian columns run at once.
    starts : int
        Starting points: the spec's values, and ``starts - 1`` drawn uniformly in z within the
        bounds (or a factor 3 / half a scale of the start where a bound is open); the lowest
        cost wins.
    seed : int
        Of the extra starts.
    max_evaluations : int
        Model runs at most per solve.
    diff_step : float
        The Jacobian's relative difference step in z (larger where the residuals are not smooth
        at small scales: they are then differenced across their roughness).
    sigma : float, optional
        The residuals' known standard deviation (1 for residuals already divided by their
        tolerances); default: estimated, s^2 = |r|^2/(N - p).

    Returns
    -------
    dict
        ``params``, ``correlation``, ``residual_rms``, ``identifiability``, ``values`` (what the
        calibrated spec takes), ``runs``, ``seconds``, ``residuals`` (the final residual vector).
    """
    if not unknowns:
        raise SpecError("--params", "nothing to fit")
    if len(unknowns) > MAX_UNKNOWNS:
        raise SpecError("--params", f"{len(unknowns)} parameters; a fit takes at most {MAX_UNKNOWNS}")
    fixed = dict(fixed or {})
    names = [u.name for u in unknowns]
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    z_starts = _z_starts(unknowns, starts, rng)
    (_, z, r, J), runs, tried = _best_start(residuals, unknowns, fixed, z_starts, threads, max_evaluations, diff_step)
    N = len(r)
    S, Vt, se_dir, unresolved, s = _directions(J, r, N - len(unknowns), sigma)
    groups, share = _groups(Vt, unresolved, names)
    unident = {i for g in groups for i in g["members"]}
    carriers = _carriers(groups, J, names)
    free = [i for i in range(len(unknowns)) if i not in unident or i in carriers]
    held = {names[i]: unknowns[i].start for i in range(len(unknowns)) if i not in free}
    z = np.array(z, dtype=float)
    for i in range(len(unknowns)):
        if i not in free:
            z[i] = unknowns[i].z_start()
    z, r, J_sub, n = _second_fit(residuals, unknowns, fixed, held, free, z, r, J, threads, max_evaluations, diff_step)
    runs += n
    dof = N - len(free)
    s, tq = _noise_and_quantile(r, dof, sigma)
    cov = s * s * linalg.pinv(J_sub.T @ J_sub) if free else np.zeros((0, 0))
    params, values = _params(unknowns, fixed, free, unident, share, z, cov, tq)
    correlation = _correlation(cov, [names[i] for i in free])
    group_docs = [_group_doc(g, names, unknowns, carriers, z, cov, free, tq) for g in groups]
    return {
        "params": params,
        "correlation": correlation,
        "residual_rms": float(math.sqrt(float(r @ r) / N)),
        "noise_estimate": s,
        "identifiability": _identifiability(S, se_dir, unresolved, Vt, names, group_docs),
        "values": values,
        "samples": N,
        "degrees_of_freedom": dof,
        "runs": runs,
        "starts": tried,
        "seconds": time.perf_counter() - t0,
        "residuals": r,
    }


def _z_starts(unknowns: list[Unknown], starts: int, rng) -> list:
    """The starting points in z: the spec's values, then ``starts - 1`` drawn uniformly within the
    bounds (or a factor 3 / half a scale of the start where a bound is open)."""
    z_starts = [np.array([u.z_start() for u in unknowns])]
    for _ in range(max(0, starts - 1)):
        z = []
        for u, zs in zip(unknowns, z_starts[0]):
            lo, hi = u.z_bounds()
            half = math.log(3.0) if u.transform != "linear" else 0.5 * (u.hi - u.lo) / u.scale
            a, b = max(lo, zs - half), min(hi, zs + half)
            z.append(rng.uniform(a, b) if b > a else zs)
        z_starts.append(np.array(z))
    return z_starts


def _best_start(residuals, unknowns, fixed, z_starts, threads, max_evaluations, diff_step):
    """``((cost, z, r, J), runs, tried)``: one solve from each start, the lowest cost (the first of equals) best."""
    runs, tried = 0, []
    best = None
    for z0 in z_starts:
        z, r, J, n, status = _solve(residuals, unknowns, fixed, z0, threads, max_evaluations, diff_step)
        runs += n
        cost = float(r @ r)
        tried.append({"start": {u.name: u.value(zi) for u, zi in zip(unknowns, z0)}, "cost": cost, "status": status})
        if best is None or cost < best[0]:
            best = (cost, z, r, J)
    return best, runs, tried


def _carriers(groups: list, J, names: list) -> set:
    """The indices of the unknowns that carry each group's determined combinations (module docstring)."""
    carriers = set()
    for g in groups:
        if g["determined"] == 1:
            w = g["weights"]
            carriers.add(max(g["members"], key=lambda i: (abs(w[names[i]]), -i)))
        elif g["determined"] > 1:  # the most independent columns of the group carry its combinations
            _, _, piv = linalg.qr(J[:, g["members"]], pivoting=True, mode="economic")
            carriers.update(g["members"][k] for k in piv[: g["determined"]])
    return carriers


def _second_fit(residuals, unknowns, fixed, held, free, z, r, J, threads, max_evaluations, diff_step):
    """``(z, r, J, runs)`` of the free unknowns fitted again with the ``held`` ones at their spec values
    (no second fit when nothing is held)."""
    if held and free:  # fit again with the unidentifiable unknowns held at their spec values
        sub = [unknowns[i] for i in free]
        z_sub, r, J_sub, n, _ = _solve(residuals, sub, {**fixed, **held}, z[free], threads, max_evaluations, diff_step)
        z[free] = z_sub
        return z, r, J_sub, n
    if held:  # nothing the data resolve: the residuals at the spec's values
        N = len(r)
        r = np.asarray(residuals({**fixed, **held}), dtype=float)
        return z, r, np.zeros((N, 0)), 1
    return z, r, J, 0


def _noise_and_quantile(r, dof: int, sigma: float | None) -> tuple[float, float]:
    """``(s, t)``: the residuals' standard deviation and the quantile of the :data:`CONFIDENCE` interval."""
    if sigma is not None:  # a known scale: normal quantiles
        return float(sigma), float(stats.norm.ppf(0.5 + CONFIDENCE / 2))
    s = math.sqrt(float(r @ r) / dof) if dof > 0 else math.inf
    return s, float(stats.t.ppf(0.5 + CONFIDENCE / 2, max(dof, 1)))


def _params(unknowns, fixed, free, unident, share, z, cov, tq) -> tuple[dict, dict]:
    """``(params, values)``: each unknown's entry of the result, and the values the calibrated spec takes."""
    params, values = {}, dict(fixed)
    for i, u in enumerate(unknowns):
        if i in free:
            k = free.index(i)
            zi, se = float(z[i]), math.sqrt(max(float(cov[k, k]), 0.0))
            params[u.name], values[u.name] = _param_entry(u, i not in unident, float(share[i]), zi, se, tq)
        else:
            params[u.name], values[u.name] = _param_entry(u, i not in unident, float(share[i]), None, None, tq)
    return params, values


def _param_entry(u: Unknown, identifiable: bool, share: float, zi: float | None, se: float | None,
                 tq: float) -> tuple[dict, float]:
    """``(entry, calibrated value)`` of one unknown at ``zi`` with standard error ``se`` in z (None: held
    at its start); only an identifiable one gets a value, an error and an interval."""
    bounds = [u.lo if math.isfinite(u.lo) else None, u.hi if math.isfinite(u.hi) else None]
    entry = {"value": None, "bounds": bounds, "std_error": None, "interval_95": None, "identifiable": identifiable,
             "start": u.start, "transform": u.transform, "unresolved_share": share}  # fmt: skip
    if zi is None:
        entry["calibrated"] = u.start
        return entry, u.start
    v = u.value(zi)
    if identifiable:
        ends = sorted((u.value(zi - tq * se), u.value(zi + tq * se)))
        zlo, zhi = u.z_bounds()
        entry.update(value=v, std_error=u.slope(zi) * se, interval_95=ends,
                     at_bound=bool(min(zi - zlo, zhi - zi) <= 1e-6 * max(1.0, abs(zi))))  # fmt: skip
    else:
        entry["calibrated"] = v
    return entry, v


def _correlation(cov, free_names: list) -> dict:
    """``{a: {b: corr}}`` of the free unknowns (None where it is not finite)."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0)) if free_names else np.zeros(0)
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(sd, sd) if free_names else np.zeros((0, 0))
    return {a: {b: (float(corr[x, y]) if np.isfinite(corr[x, y]) else None) for y, b in enumerate(free_names)}
            for x, a in enumerate(free_names)}  # fmt: skip


def _group_doc(g: dict, names: list, unknowns: list, carriers: set, z, cov, free: list, tq: float) -> dict:
    """One unidentifiable group's entry: its members, carriers and, for log unknowns with one
    determined combination, that combination prod |v_i|^w_i with its interval."""
    members = [names[i] for i in g["members"]]
    doc = {"params": members, "determined_combinations": g["determined"], "weights": g["weights"],
           "carrier": [names[i] for i in g["members"] if i in carriers]}  # fmt: skip
    w = g["weights"]
    if w is not None and all(unknowns[names.index(m)].transform in ("log", "neglog") for m in members):
        # prod |v_i|^w_i: its log is w . z, which the carrier's z alone varies in the second fit
        c = next(i for i in g["members"] if i in carriers)
        zc = sum(w[names[i]] * float(z[i]) for i in g["members"])
        se = abs(w[names[c]]) * math.sqrt(max(float(cov[free.index(c), free.index(c)]), 0.0))
        doc.update(combination=" * ".join(f"{m}^{w[m]:.3g}" for m in members if w[m] != 0), value=math.exp(zc),
                   interval_95=[math.exp(zc - tq * se), math.exp(zc + tq * se)])  # fmt: skip
    return doc


def _identifiability(S, se_dir, unresolved, Vt, names: list, group_docs: list) -> dict:
    """The result's ``identifiability``: the SVD, which directions are resolved, the groups and the rule."""
    return {
        "singular_values": [float(x) for x in S],
        "direction_std_error": [float(x) if math.isfinite(x) else None for x in se_dir],
        "unresolved": [bool(x) for x in unresolved],
        "directions": [{n: float(Vt[j, i]) for i, n in enumerate(names)} for j in range(len(S))],
        "groups": group_docs,
        "rule": (f"a direction is unresolved when its singular value is below {RTOL:g} of the largest or its "
                 f"standard error in z exceeds {MAX_DIRECTION_SE:g}; a parameter whose squared weights on them "
                 f"sum above {SHARE:g} is not identifiable"),
    }
