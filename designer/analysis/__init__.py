"""Frequency-response, stability-margin and discretisation analysis of the estimator (issue 4).

Public entry points (the report of ``designer run`` calls these)::

    from designer.analysis import analyze, write_plots
    result = analyze(model)                  # dict, JSON-ready (json.dumps(jsonable(result)))
    paths = write_plots(result, out_dir)     # PNG figures (+ analysis.json), staged atomically

and, for ``designer check``, :func:`analysis_checks`.  Submodules: ``settings`` (the spec's
[analysis] / [requirements] tables), ``transfer`` (python-control systems from the symbolic
model), ``margins``, ``response``, ``discrete``, ``tk_map``, ``describing``, ``plots``,
``checks``.  Heavy imports are deferred so that loading a spec stays cheap.
"""

from __future__ import annotations


def analyze(model, *, simulate: bool = True, grid_points: int | None = None):
    """Analyse ``model`` (see :func:`designer.analysis.core.analyze`); returns a dict."""
    from .core import analyze as _analyze

    return _analyze(model, simulate=simulate, grid_points=grid_points)


def write_plots(result, out_dir, *, json_name: str | None = "analysis.json"):
    """Write the figures of ``result`` (and ``analysis.json``) into ``out_dir``; returns paths.

    See :func:`designer.analysis.plots.write_plots`.
    """
    from .plots import write_plots as _write

    return _write(result, out_dir, json_name=json_name)


def jsonable(result):
    """``result`` as plain JSON values (numpy scalars converted, inf/nan as ``None``)."""
    from .core import jsonable as _jsonable

    return _jsonable(result)


def applies_to(model) -> bool:
    """The linear estimator analysis is defined for the paper's law with the paper's estimator
    (its (T, k) trade-off is that of an integral action on sigma)."""
    return model.spec.law == "ntsm_ude" and model.parts.info.get("estimator") == "paper"


def linear_analysis(model):
    """The linear figures ``designer check`` reports (:func:`designer.analysis.core.fast`), or
    None where the analysis does not apply."""
    if not applies_to(model):
        return None
    from .core import fast

    return fast(model, full=False)


def analysis_checks(model, results=(), linear=None, battery=None, measured=None):
    """The frequency-response, margin and requirement checks appended to ``designer check``."""
    from .checks import analysis_checks as _checks

    return _checks(model, results, linear, battery, measured)
