"""``designer sweep --sensitivity sobol|morris``: which unknowns decide each metric (SALib).

The factors are the ``[uncertainty]`` entries, each with its own law -- uniform on its support
(``rel``, ``min``/``max``), log-uniform (``log = true``: uniform in ln v, for a range over
decades), truncated normal (``normal``), whole samples (``delay_samples``: uniform on
[min, max + 1), floored) -- and the ``--grid`` axes, each uniform on [LO, HI] (its POINTS is not
used: a sensitivity design samples the range itself).  The runs are those of any sweep (the
spec's law, the ``[simulation]`` scenario with the estimator on, every metric computed in C),
planned as one run per row of the design and executed by the sweep's backends -- in-process or
on Dask.  Every run takes the scenario's noise seed: the metrics are then a function of the
factors alone, which the indices assume.

* ``sobol``: Saltelli's scheme on a scrambled Sobol' sequence (``SALib.sample.sobol``, second
  order included): ``--samples N``, a power of two, gives N (2D + 2) runs for D factors;
  ``SALib.analyze.sobol`` gives each metric's first-order and total indices S1, ST with their
  :data:`CONFIDENCE` intervals (bootstrap, :data:`RESAMPLES` resamples).
* ``morris``: ``--samples N`` trajectories of D + 1 runs on a :data:`MORRIS_LEVELS`-level grid
  (``SALib.sample.morris``; a normal entry on its support), ``SALib.analyze.morris``: mu*, its
  confidence interval and sigma of every metric's elementary effects (in the metric's unit per
  unit of the factor's range: SALib scales the design to the bounds; a log factor's range is
  in ln v).

A metric without a value in every run (a run that did not settle has no settling time) or
constant over the runs has no indices; ``sensitivity_design.skipped_metrics`` says which and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..util.figures import subplots
from ..util.numbers import number
from .plan import MAX_RUNS, Run

__all__ = ["CONFIDENCE", "MAX_FACTORS", "METHODS", "METRICS", "MORRIS_LEVELS", "RESAMPLES", "Design", "Factor", "analyse",
           "captions", "design", "factors", "figure_jobs", "figure_name", "format_lines", "section"]

METHODS = ("sobol", "morris")
#: the sweep's per-run metrics that get indices, l2 first (TABLE_COLUMNS' numbers)
METRICS = ("l2", "energy", "max_abs_u", "tv_u_per_s", "settling_time", "max_abs_e1", "max_abs_w_error")
#: the level of the reported confidence intervals
CONFIDENCE = 0.95
#: SALib's bootstrap resamples for the confidence intervals
RESAMPLES = 100
#: the grid levels of the Morris design
MORRIS_LEVELS = 4
#: the most factors of one design
MAX_FACTORS = 32


@dataclass(frozen=True)
class Factor:
    """One input of the design: an ``[uncertainty]`` entry (``kind = "uncertainty"``) or a grid
    axis (``"grid"``), with how its values are drawn."""

    name: str
    kind: str
    lo: float
    hi: float
    law: str  # "uniform", "log", "normal", "integer"
    mean: float = 0.0  # normal: the nominal value
    sd: float = 0.0  # normal: the standard deviation

    def salib(self, method: str) -> tuple[list, str]:
        """``(bounds, dist)`` of this factor in SALib's problem (a log factor in ln v)."""
        if self.law == "log":
            return [math.log(self.lo), math.log(self.hi)], "unif"
        if self.law == "integer":
            return [self.lo, self.hi + 1.0], "unif"
        if self.law == "normal" and method == "sobol":
            return [self.lo, self.hi, self.mean, self.sd], "truncnorm"
        return [self.lo, self.hi], "unif"

    def values(self, column: np.ndarray) -> np.ndarray:
        """The design's column in SALib's coordinate as this factor's values."""
        if self.law == "log":
            return np.exp(column)
        if self.law == "integer":
            return np.minimum(np.floor(column), self.hi)
        return column

    def describe(self) -> str:
        """The factor's distribution in words: ``"log-uniform on [0.5, 2]"``."""
        what = {"uniform": "uniform", "log": "log-uniform", "normal": f"normal (sd {self.sd:g}, truncated)",
                "integer": "whole samples, uniform"}[self.law]  # fmt: skip
        return f"{what} on [{self.lo:g}, {self.hi:g}]"


def factors(spec, axes) -> list[Factor]:
    """The design's factors: every ``[uncertainty]`` entry, then every grid axis."""
    out = []
    for e in spec.uncertainty.entries:
        lo, hi = e.law.support(e.nominal)
        if e.law.integer:
            law = "integer"
        elif e.law.kind == "normal":
            law = "normal"
        else:
            law = "log" if e.law.log else "uniform"
        if not hi > lo:
            raise SpecError(f"uncertainty.{e.name}", "a sensitivity factor needs a range (its spread is 0)")
        out.append(Factor(e.name, "uncertainty", lo, hi, law, e.nominal, abs(e.nominal) * e.law.a))
    for ax in axes:
        lo, hi = min(ax.values), max(ax.values)
        if not hi > lo:
            raise SpecError("--grid", f"{ax.name}: a sensitivity factor needs LO < HI")
        out.append(Factor(ax.name, "grid", lo, hi, "uniform"))
    if not out:
        raise SpecError("--sensitivity", "needs factors: [uncertainty] entries or --grid axes")
    if len(out) > MAX_FACTORS:
        raise SpecError("--sensitivity", f"{len(out)} factors; at most {MAX_FACTORS}")
    return out


@dataclass
class Design:
    """A sampled design: the factors, the sample in SALib's coordinate (``X``), and per run the
    ``[uncertainty]`` values (``draws``) and the grid point (``points``)."""

    method: str
    base: int
    seed: int
    factors: list
    X: np.ndarray
    draws: list
    points: list

    def runs(self, law: str) -> list[Run]:
        """One run per row, each its own draw and grid point."""
        return [Run(i, law, i, i) for i in range(len(self.X))]


def _problem(method, fs):
    bounds, dists = zip(*(f.salib(method) for f in fs))
    out = {"num_vars": len(fs), "names": [f.name for f in fs], "bounds": list(bounds)}
    if method == "sobol":
        out["dists"] = list(dists)
    return out


def design(spec, axes, method: str, samples: int, seed: int, compare_all: bool = False) -> Design:
    """The design of ``method`` with ``samples`` base samples (Sobol) or trajectories (Morris)."""
    if method not in METHODS:
        raise SpecError("--sensitivity", f"must be one of {', '.join(METHODS)}, got {method!r}")
    if compare_all:
        raise SpecError("--sensitivity", "analyses the spec's own law: drop --compare")
    fs = factors(spec, axes)
    d = len(fs)
    if method == "sobol":
        if samples < 2 or samples & (samples - 1):
            raise SpecError("--samples", f"Saltelli's base sample N must be a power of two >= 2 (the Sobol' sequence's "
                                         f"balance), got {samples}")  # fmt: skip
        runs = samples * (2 * d + 2)
    else:
        if samples < 2:
            raise SpecError("--samples", f"Morris needs at least 2 trajectories, got {samples}")
        runs = samples * (d + 1)
    if runs > MAX_RUNS:
        raise SpecError("--samples", f"{runs} runs planned ({method}, {d} factors); the limit is {MAX_RUNS}")
    from SALib.sample import morris as morris_sample  # SALib loads scipy.stats: only a sensitivity sweep pays
    from SALib.sample import sobol as sobol_sample

    problem = _problem(method, fs)
    if method == "sobol":
        X = sobol_sample.sample(problem, samples, calc_second_order=True, scramble=True, seed=seed)
    else:
        X = morris_sample.sample(problem, samples, num_levels=MORRIS_LEVELS, seed=seed)
    values = np.column_stack([f.values(X[:, j]) for j, f in enumerate(fs)])
    unc = [j for j, f in enumerate(fs) if f.kind == "uncertainty"]
    grid = [j for j, f in enumerate(fs) if f.kind == "grid"]
    draws = [{fs[j].name: float(row[j]) for j in unc} for row in values]
    points = [{fs[j].name: float(row[j]) for j in grid} for row in values]
    return Design(method, int(samples), int(seed), fs, X, draws, points)


def _finite_or_none(v) -> float | None:
    """A SALib index as JSON takes it: None where it is not a finite number."""
    v = float(v)
    return v if math.isfinite(v) else None


def _metric_values(rows, metric):
    return np.array([np.nan if r[metric] is None else float(r[metric]) for r in rows], dtype=float)


def analyse(dsg: Design, rows) -> dict:
    """``{"sensitivity": {metric: {factor: indices}}, "sensitivity_design": {...}}`` of the runs
    ``rows`` (in design order), for the sweep's document."""
    from SALib.analyze import morris as morris_analyze
    from SALib.analyze import sobol as sobol_analyze

    problem = _problem(dsg.method, dsg.factors)
    out, skipped = {}, {}
    for metric in METRICS:
        y = _metric_values(rows, metric)
        bad = int(np.sum(~np.isfinite(y)))
        if bad:
            why = "did not settle" if metric == "settling_time" else "gave no finite value"
            skipped[metric] = f"{bad} of {len(y)} runs {why}"
            continue
        if float(np.ptp(y)) <= 1e-12 * max(1.0, float(np.max(np.abs(y)))):
            skipped[metric] = "constant over the runs"
            continue
        if dsg.method == "sobol":
            res = sobol_analyze.analyze(problem, y, calc_second_order=True, num_resamples=RESAMPLES,
                                        conf_level=CONFIDENCE, seed=dsg.seed)  # fmt: skip
            out[metric] = {f.name: {k: _finite_or_none(res[k][j]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
                           for j, f in enumerate(dsg.factors)}  # fmt: skip
        else:
            res = morris_analyze.analyze(problem, dsg.X, y, num_resamples=RESAMPLES, conf_level=CONFIDENCE,
                                         num_levels=MORRIS_LEVELS, seed=dsg.seed)  # fmt: skip
            out[metric] = {f.name: {k: _finite_or_none(res[k][j]) for k in ("mu_star", "mu_star_conf", "sigma")}
                           for j, f in enumerate(dsg.factors)}  # fmt: skip
    info = {
        "method": dsg.method,
        "samples": dsg.base,
        "runs": len(dsg.X),
        "seed": dsg.seed,
        "confidence": CONFIDENCE,
        "resamples": RESAMPLES,
        "factors": {f.name: {"kind": f.kind, "law": f.describe(), "lo": f.lo, "hi": f.hi} for f in dsg.factors},
        "skipped_metrics": skipped,
        "definition": ("Sobol: S1 first-order, ST total index (Saltelli 2010 / Jansen estimators of SALib), each with "
                       "its bootstrap confidence half-width" if dsg.method == "sobol" else
                       "Morris: mu_star the mean |elementary effect|, sigma their standard deviation (SALib), "
                       "mu_star_conf its bootstrap confidence half-width"),
    }
    if dsg.method == "morris":
        info["levels"] = MORRIS_LEVELS
    return {"sensitivity": out, "sensitivity_design": info}


def figure_name(metric: str) -> str:
    """The file name of the sensitivity figure of ``metric``."""
    return f"sensitivity_{metric}.png"


def captions() -> dict:
    """file -> caption of every sensitivity figure a sweep can write."""
    return {figure_name(m): f"Sensitivity of {m} to each factor: the longer the bar, the more of {m}'s spread it "
                            f"decides (error bars: the {CONFIDENCE:.0%} confidence interval); a factor whose bar "
                            f"holds zero inside its error bar is not shown to matter." for m in METRICS}  # fmt: skip


def _nan(v) -> float:
    return math.nan if v is None else v


def _bars(metric, indices, method):
    def build():
        names = list(indices)
        fig, ax = subplots(figsize=(max(5.0, 1.0 + 0.9 * len(names)), 3.8))
        x = np.arange(len(names))
        if method == "sobol":
            pairs = (("S1", "first order S1", -0.2), ("ST", "total ST", 0.2))
            for key, label, dx in pairs:
                ax.bar(x + dx, [_nan(indices[n][key]) for n in names], width=0.4,
                       yerr=[_nan(indices[n][key + "_conf"]) for n in names], capsize=3, label=label)  # fmt: skip
            ax.set_ylabel("Sobol index")
        else:
            ax.bar(x - 0.2, [_nan(indices[n]["mu_star"]) for n in names], width=0.4,
                   yerr=[_nan(indices[n]["mu_star_conf"]) for n in names], capsize=3, label="mu*")  # fmt: skip
            ax.bar(x + 0.2, [_nan(indices[n]["sigma"]) for n in names], width=0.4, label="sigma")
            ax.set_ylabel(f"elementary effect on {metric}")
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=30, ha="right", fontsize=8)
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_title(f"Sensitivity of {metric} ({method})", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    return build


def figure_jobs(doc) -> list:
    """``[(file name, builder)]``: a bar chart per analysed metric (none without a sensitivity)."""
    sens = doc.get("sensitivity") or {}
    method = (doc.get("sensitivity_design") or {}).get("method")
    return [(figure_name(m), _bars(m, idx, method)) for m, idx in sens.items()]


def _f(v, spec: str) -> str:
    return number(v, spec)


def _rows(indices, method):
    if method == "sobol":
        return [[n, f"{_f(v['S1'], '.3f')} +- {_f(v['S1_conf'], '.3f')}", f"{_f(v['ST'], '.3f')} +- {_f(v['ST_conf'], '.3f')}"]
                for n, v in indices.items()]  # fmt: skip
    return [[n, f"{_f(v['mu_star'], '.4g')} +- {_f(v['mu_star_conf'], '.3g')}", _f(v["sigma"], ".4g")]
            for n, v in indices.items()]  # fmt: skip


def section(doc, fig_dir: str = "") -> dict:
    """The report's section on a sweep's sensitivity (for ``write_report``'s ``extra_sections``)."""
    info = doc["sensitivity_design"]
    method = info["method"]
    head = ["factor", "S1", "ST"] if method == "sobol" else ["factor", "mu*", "sigma"]
    tables = [{"caption": f"{metric}: {info['definition']}", "header": head, "rows": _rows(idx, method)}
              for metric, idx in doc["sensitivity"].items()]  # fmt: skip
    factors_text = "; ".join(f"{n} ({v['kind']}: {v['law']})" for n, v in info["factors"].items())
    skipped = "; ".join(f"{m}: {why}" for m, why in info["skipped_metrics"].items())
    text = (f"{method.capitalize()} sensitivity of the sweep's metrics, {info['runs']} runs ({info['samples']} "
            f"{'base samples' if method == 'sobol' else 'trajectories'}, seed {info['seed']}) over {factors_text}. "
            f"Intervals at {info['confidence']:.0%} ({info['resamples']} bootstrap resamples)."
            + (f" Not analysed: {skipped}." if skipped else ""))  # fmt: skip
    return {"title": "Sensitivity (designer sweep --sensitivity)", "text": text, "tables": tables, "dir": fig_dir,
            "figures": [name for name, _ in figure_jobs(doc)]}  # fmt: skip


def format_lines(doc) -> list[str]:
    """The sensitivity table ``designer sweep`` prints (none without one)."""
    if not doc.get("sensitivity_design"):
        return []
    info = doc["sensitivity_design"]
    method = info["method"]
    lines = [f"sensitivity ({method}, {info['runs']} runs; +- the {info['confidence']:.0%} interval):"]
    for metric, idx in doc["sensitivity"].items():
        lines.append(f"  {metric}:")
        for row in _rows(idx, method):
            lines.append(f"    {row[0]:<18} " + ("S1 " if method == "sobol" else "mu* ") + row[1] + "   "
                         + ("ST " if method == "sobol" else "sigma ") + row[2])  # fmt: skip
    for m, why in info["skipped_metrics"].items():
        lines.append(f"  {m}: not analysed ({why})")
    return lines
