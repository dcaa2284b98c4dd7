"""The report page of ``designer run``: one self-contained HTML file to read or to mail.

The overall verdict comes first (generated, verified, stable on the measured loop, the
requirements), then the checks with a hint for each one that warns or fails, the paper's claims,
the verification, the simulation's metrics and every figure with a caption saying what to look
for.  Figures are embedded as data URIs: the file requests nothing from anywhere.
"""

from __future__ import annotations

import base64
import datetime
import platform
import re
import tempfile
from pathlib import Path

from .._version import __version__
from ..analysis.plots import CAPTIONS as ANALYSIS_CAPTIONS
from ..checks.hints import hint
from ..codegen.render import render_html
from ..fit import CAPTIONS as FIT_CAPTIONS
from ..fit import fit_section
from ..laws import style
from ..sim.figures import CAPTIONS as SIM_CAPTIONS
from ..studies.sensing import CAPTIONS as SENSING_CAPTIONS
from ..studies.switch_off_section import switch_off_sections
from ..sweep import sensitivity
from ..sweep.figures import CAPTIONS as SWEEP_CAPTIONS
from ..tune import CAPTIONS as TUNE_CAPTIONS
from ..tune import PARETO
from ..util.numbers import number
from ..verification import REL_BOUND
from .evidence import EVIDENCE_CAPTION, EVIDENCE_FIGURE

__all__ = ["CAPTIONS", "fit_report", "sensitivity_report", "tuning_report", "tuning_section", "verdict",
           "write_report"]  # fmt: skip

TEMPLATE = "report/report.html.jinja"
#: file name -> what to look for, for every figure the report can show (one table per producer)
CAPTIONS = {**SIM_CAPTIONS, **ANALYSIS_CAPTIONS, EVIDENCE_FIGURE: EVIDENCE_CAPTION, **SWEEP_CAPTIONS, **SENSING_CAPTIONS, **TUNE_CAPTIONS, **FIT_CAPTIONS,
            **sensitivity.captions()}  # fmt: skip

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


def _claims_line(claims: dict) -> dict:
    """The verdict's line on the paper's claims: which the measurements refute (look), or none."""
    refuted = [c["id"] for c in claims["claims"] if c["verdict"] == "refuted"]
    counts = {}
    for c in claims["claims"]:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    tally = ", ".join(f"{n} {v}" for v, n in counts.items())
    return {"what": "the paper's claims", "ok": None if refuted else True,
            "text": (f"refuted on this design: {', '.join(refuted)}; " if refuted else "") + tally}


def anchor(title: str) -> str:
    """The id of a report section's heading (its title, lower case, words joined by -)."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def _contents(leading, checks, claims, verify, sim, sections) -> list[tuple[str, str]]:
    """The report's table of contents, ``[(anchor, title)]`` in the page's order."""
    toc = [(anchor(sec["title"]), sec["title"]) for sec in leading]
    toc += [("checks", "Checks")] if checks else []
    toc += [("claims", "The paper's claims")] if claims else []
    toc += [("verification", "Verification of the generated C")] if verify else []
    toc += [("simulation", "Simulation")] if sim else []
    toc += [(anchor(sec["title"]), sec["title"]) for sec in sections]
    return toc + [("spec", "The spec")]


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


def _embedded_sections(out: Path, sections) -> list[dict]:
    """Each section with its figures read from ``out/<dir>`` and embedded."""
    done = []
    for sec in sections:
        sec = dict(sec)
        sec["embedded"] = _embed(out / sec.get("dir", ""), sec.get("figures", ()))
        done.append(sec)
    return done


def write_report(out_dir, spec, title, checks, verify=None, sim=None, fig_dir="simulation", extra_sections=(),
                 claims=None, summary=None, lead_sections=()):
    """Write ``report.html`` into ``out_dir``: the verdict, the checks with their status and a hint
    where they warn or fail, the claims, the verification, the simulation's metrics and figures,
    and ``extra_sections`` (dicts: title, text, pre, tables -- each {caption, header, rows} --, dir,
    figures), every figure embedded; ``lead_sections`` (the same dicts) come right after the verdict
    (a refused design's evidence: the first screen says why).  ``summary``: the verdict's lines (``[{"what", "ok", "text"}]``)
    for a report that is not a design's (a fit, a sensitivity sweep; default :func:`verdict`).

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    out = Path(out_dir)
    summary = list(summary if summary is not None else verdict(checks, verify))
    if claims:
        summary.append(_claims_line(claims))
    band = None
    sim_figures = []
    if sim:
        band = next(iter(sim["laws"].values()))["settling_band"]
        sim_figures = _embed(out / fig_dir, sim.get("figures", ()))
    sections = _embedded_sections(out, [*extra_sections, *switch_off_sections(sim)])  # with the rig's decomposition
    leading = _embedded_sections(out, lead_sections)
    text = render_html(
        TEMPLATE,
        version=__version__,
        spec=spec,
        title=title,
        code_dir=str(out),
        verdict=summary,
        toc=_contents(leading, checks, claims, verify, sim, sections),
        anchor=anchor,
        made={"version": __version__, "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
              "host": platform.node() or "unknown host"},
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
        lead_sections=leading,
        claims=claims,
    )
    path = out / "report.html"
    path.write_text(text, encoding="utf-8")
    return path


def _num(x, fmt=".4g") -> str:
    return number(x, fmt)


def tuning_section(doc: dict, fig_dir: str = "") -> dict:
    """The report's section on ``designer tune``'s ``tune.json`` document: the protocol, each law's
    objective before and after (and on the held-out worlds), its gains and scenario metrics, and
    the Pareto figure (in ``fig_dir``)."""
    rows = []
    for key, v in doc["laws"].items():
        m = v["metrics"] or {}
        held = ((v.get("held_out") or {}).get("tuned") or {}).get("objective")
        gains = ", ".join(f"{n} = {_num(x) if isinstance(x, float) else x}" for n, x in (v["gains"] or {}).items())
        rows.append([style(key)[0], _num(v["initial_objective"]), _num(v["objective"]), _num(held), _num(m.get("l2")),
                     _num(m.get("tv_u_per_s")), _num(m.get("max_abs_u")), _num(m.get("saturated_fraction"), ".1%"),
                     gains if v["feasible"] else f"infeasible -- {v['binding']['text']}"])  # fmt: skip
    eng = doc["engine"]
    weights = ", ".join(f"{k} {w:g}" for k, w in doc["objective"]["weights"].items() if w)
    text = (f"Every law was tuned with the same budget ({doc['budget']} evaluations), seed ({doc['seed']}), objective "
            f"(weights {weights}) and constraints ({', '.join(doc['constraints'])}): {doc['objective']['definition']}. "
            f"Search worlds: {', '.join(doc['search_worlds'])}; held out: {', '.join(doc['held_out_worlds']) or 'none'}. "
            f"{eng['evaluations']} evaluations in {eng['search_seconds']:.1f} s on {eng['backend']} "
            f"({eng['workers']} worker(s), {_num(eng['c_fraction'], '.0%')} of their time in C).")  # fmt: skip
    table = {"caption": "the scenario's metrics at the tuned gains; J on the search and held-out worlds",
             "header": ["law", "J (starting gains)", "J tuned", "J held out", "l2(e1)", "TV(u)/s", "max|u|", "at a limit",
                        "tuned gains"], "rows": rows}  # fmt: skip
    return {"title": "Tuning (designer tune)", "text": text, "tables": [table], "dir": fig_dir, "figures": [PARETO]}


def tuning_report(spec, result) -> bytes:
    """``report.html`` of a :class:`designer.tune.TuneResult`: the tuned spec of ``spec``'s own law
    (its checks) when there is one, with :func:`tuning_section`; the bytes, for a staged write."""
    main = result.laws[0]
    shown = result.specs.get(main, spec)
    with tempfile.TemporaryDirectory(prefix="designer-tune-report-") as tmp:
        (Path(tmp) / PARETO).write_bytes(result.figure)
        path = write_report(tmp, shown, f"{spec.name}: designer tune", result.checks.get(main, []),
                            extra_sections=[tuning_section(result.doc)])  # fmt: skip
        return path.read_bytes()


def _report_bytes(spec, title, figures: dict, section: dict, summary: list) -> bytes:
    """``report.html`` of one section and its figures (``{name: PNG bytes}``), as bytes for a staged write."""
    with tempfile.TemporaryDirectory(prefix="designer-report-") as tmp:
        for name, data in figures.items():
            (Path(tmp) / name).write_bytes(data)
        return write_report(tmp, spec, title, [], extra_sections=[section], summary=summary).read_bytes()


def fit_report(spec, doc: dict, files: dict) -> bytes:
    """``report.html`` of a ``designer fit`` (``doc``, the files of :func:`designer.fit.fit_files`): the
    calibrated spec ``spec`` and :func:`designer.fit.fit_section`."""
    params = doc["params"].values()
    ident = sum(1 for e in params if e["identifiable"])
    summary = [{"what": "fitted", "ok": True if ident == len(doc["params"]) else None,
                "text": f"{ident} of {len(doc['params'])} parameters identifiable from the log; residual rms "
                        f"{doc['residual_rms']:.4g} m (at the spec's values {doc['residual_rms_start']:.4g} m)"},
               {"what": "next", "ok": None, "text": f"designer check {doc['calibrated_spec']}, then designer tune it"}]
    pngs = {n: files[n] for n in fit_section(doc)["figures"] if n in files}
    return _report_bytes(spec, f"{spec.name}: designer fit", pngs, fit_section(doc), summary)


def sensitivity_report(spec, doc: dict, out_dir) -> bytes:
    """``report.html`` of a sensitivity sweep ``doc`` whose figures are in ``out_dir``."""
    sec = sensitivity.section(doc)
    pngs = {n: (Path(out_dir) / n).read_bytes() for n in sec["figures"] if (Path(out_dir) / n).is_file()}
    info = doc["sensitivity_design"]
    summary = [{"what": "analysed", "ok": True if not info["skipped_metrics"] else None,
                "text": f"{len(doc['sensitivity'])} metrics over {len(info['factors'])} factors, {info['runs']} runs "
                        f"({info['method']})" + (f"; not analysed: {', '.join(info['skipped_metrics'])}"
                                                 if info["skipped_metrics"] else "")}]  # fmt: skip
    return _report_bytes(spec, f"{spec.name}: designer sweep --sensitivity {info['method']}", pngs, sec, summary)
