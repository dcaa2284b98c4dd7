"""The report page of ``designer run``: checks, verification, metrics table and figures."""

from __future__ import annotations

from pathlib import Path

from .._version import __version__
from ..codegen.render import render_html
from ..laws import style
from ..verify import REL_BOUND

__all__ = ["write_report"]

TEMPLATE = "report/report.html.jinja"


def write_report(out_dir, spec, title, checks, verify=None, sim=None, fig_dir="simulation", extra_sections=(),
                 claims=None):
    """Write ``report.html`` into ``out_dir``: the checks with their status, the claims, the verification,
    the simulation's metrics and figures, and ``extra_sections`` (title, text, figure folder, figures);
    returns its path."""
    out = Path(out_dir)
    band = None
    if sim:
        band = next(iter(sim["laws"].values()))["settling_band"]
    text = render_html(
        TEMPLATE,
        version=__version__,
        spec=spec,
        title=title,
        code_dir=str(out),
        checks=checks,
        verify=verify,
        bound=REL_BOUND,
        sim=sim,
        band=band,
        labels={k: style(k)[0] for k in (sim["laws"] if sim else {})},
        definitions="; ".join(f"{k}: {v}" for k, v in (sim or {}).get("definitions", {}).items()),
        fig_dir=fig_dir,
        extra_sections=list(extra_sections),
        claims=claims,
    )
    path = out / "report.html"
    path.write_text(text, encoding="utf-8")
    return path
