"""The fit as text: the table ``designer fit`` prints and the report's section."""

from __future__ import annotations

from ..util.numbers import number
from .figures import OVERLAY, RESIDUALS, TARGETS

__all__ = ["fit_section", "format_fit", "param_rows", "target_rows"]


def _g(x, spec=".4g") -> str:
    return number(x, spec)


def param_rows(doc: dict) -> list[list[str]]:
    """One row per fitted parameter: name, start, value, std error, 95 % interval, identifiable."""
    rows = []
    for name, e in doc["params"].items():
        ci = e["interval_95"]
        shown = "not identifiable" if not e["identifiable"] else ("at a bound" if e.get("at_bound") else "yes")
        rows.append([name, _g(e["start"], ".6g"), _g(e["value"], ".6g"), _g(e["std_error"], ".3g"),
                     f"[{_g(ci[0], '.6g')}, {_g(ci[1], '.6g')}]" if ci else "-", shown])  # fmt: skip
    return rows


def _groups_text(doc: dict) -> list[str]:
    out = []
    for g in doc["identifiability"]["groups"]:
        if g.get("combination"):
            lo, hi = g["interval_95"]
            out.append(f"{', '.join(g['params'])}: only {g['combination']} = {g['value']:.4g} (95 % [{lo:.4g}, {hi:.4g}]) "
                       f"is determined; {', '.join(g['carrier'])} carries it in the calibrated spec")  # fmt: skip
        else:
            out.append(f"{', '.join(g['params'])}: {g['determined_combinations']} combination(s) determined; "
                       "kept at the spec's values")  # fmt: skip
    return out


def _source(doc: dict) -> str:
    log = doc["log"]
    if log is None:
        return f"the spec's [fit.targets] ({len(doc['targets'])} summaries of the [simulation] scenario)"
    return f"{log['rows']} samples of {log['source']} ({doc['replay']['mode']} replay)"


def _unit(doc: dict) -> str:
    return "m" if doc["log"] is not None else "tolerances"


def target_rows(doc: dict) -> list[list[str]]:
    """One row per summary target: name, stated value, tolerance, the model's at the start and fitted."""
    return [[n, _g(t["value"]), _g(t["tolerance"]), _g(t["start"]), _g(t["fitted"])]
            for n, t in (doc.get("targets") or {}).items()]  # fmt: skip


def format_fit(doc: dict) -> str:
    """The summary ``designer fit`` prints."""
    s = doc["solver"]
    lines = [f"{doc['name']}: {_source(doc)}, {s['runs']} runs in {s['seconds']:.1f} s, {s['starts']} start(s)",
             f"  {'parameter':<16} {'start':>11} {'fitted':>11} {'std err':>10} {'95 % interval':>26}  identifiable"]  # fmt: skip
    for row in param_rows(doc):
        lines.append(f"  {row[0]:<16} {row[1]:>11} {row[2]:>11} {row[3]:>10} {row[4]:>26}  {row[5]}")
    unit = _unit(doc)
    lines.append(f"  residual rms {doc['residual_rms']:.4g} {unit} (at the spec's values {doc['residual_rms_start']:.4g} "
                 f"{unit})")  # fmt: skip
    for row in target_rows(doc):
        lines.append(f"  target {row[0]}: {row[1]} +- {row[2]}; model {row[3]} -> {row[4]}")
    lines += [f"  {t}" for t in _groups_text(doc)]
    return "\n".join(lines)


def fit_section(doc: dict, fig_dir: str = "") -> dict:
    """The report's section on a ``fit.json`` document (:func:`designer.app.report.write_report`'s
    ``extra_sections``), its figures in ``fig_dir``."""
    s, unit = doc["solver"], _unit(doc)
    text = (f"{_source(doc)}: {doc['replay']['how']}. Solver: {s['method']}, {s['starts']} start(s), "
            f"{s['runs']} model runs in {s['seconds']:.1f} s. Residual rms {doc['residual_rms']:.4g} {unit} (at the "
            f"spec's values {doc['residual_rms_start']:.4g} {unit}); the noise estimate s = "
            f"{doc['noise_estimate']:.4g} {unit}. " + " ".join(_groups_text(doc)))  # fmt: skip
    table = {"caption": "fitted parameters: 95 % intervals from the Gauss-Newton covariance s^2 (J^T J)^-1 in the fit's "
                        "coordinates; identifiability from the Jacobian's singular values",
             "header": ["parameter", "spec's value", "fitted", "std error", "95 % interval", "identifiable"],
             "rows": param_rows(doc)}  # fmt: skip
    tables = [table]
    if doc["log"] is None:
        tables.append({"caption": "summary targets: the stated value and tolerance, the model's at the spec's values "
                                  "and fitted", "header": ["target", "stated", "tolerance", "model (spec)",
                                                           "model (fitted)"], "rows": target_rows(doc)})  # fmt: skip
    figures = [TARGETS] if doc["log"] is None else [OVERLAY, RESIDUALS]
    return {"title": "Calibration (designer fit)", "text": text, "tables": tables, "dir": fig_dir, "figures": figures}
