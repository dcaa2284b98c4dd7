"""Frequency-response, stability-margin and discretisation analysis of the estimator (issue 4),
with the measured layer beside every linear figure.

Entry points (``designer analyze`` and the report of ``designer run`` call these)::

    from designer.analysis import analyze, write_plots
    result = analyze(model)                  # dict, JSON-ready (json.dumps(jsonable(result)))
    paths = write_plots(result, out_dir)     # PNG figures (+ analysis.json), staged atomically

Modules: ``transfer`` (python-control systems from the symbolic model), ``margins``,
``response``, ``discrete``, ``tk_map``, ``describing``, ``core`` (the analysis itself),
``requirements`` (the figure each requirement is judged on), ``plots``, ``summary``.
"""

from __future__ import annotations

from .core import analyze, applies_to, jsonable, linear_figures, not_applicable
from .plots import write_plots

__all__ = ["analyze", "applies_to", "jsonable", "linear_figures", "not_applicable", "write_plots"]
