"""The report page of ``designer run``: one self-contained HTML file to read or to mail.

The overall verdict comes first (generated, verified, stable on the measured loop, the
requirements), then the checks with a hint for each one that warns or fails, the paper's claims,
the verification, the simulation's metrics and every figure with a caption saying what to look
for.  Figures are embedded as data URIs: the file requests nothing from anywhere.
"""

from __future__ import annotations

import base64
from pathlib import Path

from .._version import __version__
from ..analysis.plots import CAPTIONS as ANALYSIS_CAPTIONS
from ..checks.hints import hint
from ..codegen.render import render_html
from ..laws import style
from ..sim.figures import CAPTIONS as SIM_CAPTIONS
from ..studies.sensing import CAPTIONS as SENSING_CAPTIONS
from ..sweep.figures import CAPTIONS as SWEEP_CAPTIONS
from ..verification import REL_BOUND
from ..studies.switch_off_section import switch_off_sections

__all__ = ["write_report", "verdict", "CAPTIONS"]

TEMPLATE = "report/report.html.jinja"
#: file name -> what to look for, for every figure the report can show (one table per producer)
CAPTIONS = {**SIM_CAPTIONS, **ANALYSIS_CAPTIONS, **SWEEP_CAPTIONS, **SENSING_CAPTIONS}

#: the measured checks that say whether the loop is stable (the spec's law)
STABILITY_CHECKS = ("l.sim", "l", "m")


def verdict(checks, verify=None, generated=True) -> list[dict]:
    """The report's first lines: ``[{"what", "ok" (True/False/None), "text"}]`` -- generated?
    verified? stable on the measured loop? requirements met? no check in error?"""
    by_id = {r.id: r for r in checks}
    errors = [r for r in checks if r.severity == "error"]
    warnings = [r for r in checks if r.severity == "warning"]
    out = [{"what": "generated", "ok": bool(generated) and not errors,
            "text": "C and Python reference written" if generated and not errors else
                    "refused: a check is in error"}]  # fmt: skip
    if verify is not None:
        out.append({"what": "verified", "ok": bool(verify.ok),
                    "text": f"C vs Python max rel {verify.max_cpy_rel:.3g}, C vs model {verify.max_cmodel_rel:.3g} "
                            f"(bound {REL_BOUND:g}) on {verify.samples} samples"})  # fmt: skip
    stab = [by_id[c] for c in STABILITY_CHECKS if c in by_id]
    if stab:
        out.append({"what": "stable (measured)", "ok": _grade(stab),
                    "text": "; ".join(f"({r.id}) {r.severity}, {r.status}" for r in stab)})  # fmt: skip
    reqs = [r for r in checks if r.id.startswith("req.")]
    if reqs:
        out.append({"what": "requirements", "ok": all(r.severity == "pass" for r in reqs),
                    "text": "; ".join(f"{r.id[4:]}: {r.severity}" for r in reqs)})  # fmt: skip
    out.append({"what": "checks", "ok": _grade(checks),
                "text": f"{len(checks)} checks: {len(errors)} error, {len(warnings)} warning"})
    return out


def _grade(results):
    """False for an error among ``results``, None (attention) for a warning, else True."""
    sev = {r.severity for r in results}
    return False if "error" in sev else (None if "warning" in sev else True)


def _embed(folder: Path, names) -> list[dict]:
    figs = []
    for name in names:
        path = folder / name
        if not path.is_file():
            continue
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        figs.append({"name": name, "src": f"data:image/png;base64,{data}", "caption": CAPTIONS.get(name, "")})
    return figs


def write_report(out_dir, spec, title, checks, verify=None, sim=None, fig_dir="simulation", extra_sections=(),
                 claims=None):
    """Write ``report.html`` into ``out_dir``: the verdict, the checks with their status and a hint
    where they warn or fail, the claims, the verification, the simulation's metrics and figures,
    and ``extra_sections`` (dicts: title, text, pre, tables -- each {caption, header, rows} --, dir,
    figures), every figure embedded.

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    out = Path(out_dir)
    band = None
    sim_figures = []
    if sim:
        band = next(iter(sim["laws"].values()))["settling_band"]
        sim_figures = _embed(out / fig_dir, sim.get("figures", ()))
    sections = []
    for sec in [*extra_sections, *switch_off_sections(sim)]:  # the rig's switch-off decomposition, if any
        sec = dict(sec)
        sec["embedded"] = _embed(out / sec.get("dir", ""), sec.get("figures", ()))
        sections.append(sec)
    text = render_html(
        TEMPLATE,
        version=__version__,
        spec=spec,
        title=title,
        code_dir=str(out),
        verdict=verdict(checks, verify),
        checks=checks,
        hints={r.id: hint(r.id) for r in checks if r.severity != "pass"},
        verify=verify,
        bound=REL_BOUND,
        sim=sim,
        sim_figures=sim_figures,
        band=band,
        labels={k: style(k)[0] for k in (sim["laws"] if sim else {})},
        definitions="; ".join(f"{k}: {v}" for k, v in (sim or {}).get("definitions", {}).items()),
        extra_sections=sections,
        claims=claims,
    )
    path = out / "report.html"
    path.write_text(text, encoding="utf-8")
    return path
