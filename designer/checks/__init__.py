"""Named design checks: each one proves (or refutes) a property on the spec's own objects.

Severity: ``error`` is a violated condition or a provably unstable design (generate refuses);
``warning`` is a property the paper claims that does not hold for this spec; ``pass`` is
proven (or, for the numerical check (l.sim), measured).
"""

from __future__ import annotations

from dataclasses import dataclass, field

SEVERITIES = ("pass", "warning", "error")


@dataclass
class CheckResult:
    id: str  # "a" ... "l", or "l.sim": the letters, so the output reads like the paper
    title: str
    severity: str
    message: str
    data: dict = field(default_factory=dict)

    def as_dict(self):
        return {"id": self.id, "title": self.title, "severity": self.severity, "message": self.message, "data": self.data}


def run_checks(model) -> list[CheckResult]:
    """Every check of the model's law; with a [differentiator], the law's checks run on the
    same design with an exact velocity, and the differentiator has its own check."""
    from ..model import law_model as design
    from .common import common_checks, differentiator_check

    law_model = design(model.spec) if model.spec.differentiator is not None else model
    results = common_checks(law_model) + list(law_model.law.checks(law_model))
    from ..analysis import analysis_checks  # frequency response, margins, (T, k) claims, limit cycles

    results += analysis_checks(law_model, results)
    if model.spec.differentiator is not None:
        results.append(differentiator_check(model))
    for r in results:
        assert r.severity in SEVERITIES, r
    return results


def worst(results) -> str:
    order = {s: i for i, s in enumerate(SEVERITIES)}
    return max((r.severity for r in results), key=order.__getitem__, default="pass")


def format_results(model, results) -> str:
    spec = model.spec
    lines = [f"{spec.name}: {model.parts.title}; Ts = {spec.sample_time:g} s"]
    width = max(len(r.id) for r in results) + 2
    for r in results:
        lines.append(f"  {r.severity:<7} {('(' + r.id + ')'):<{width}} {r.title}: {r.message}")
    counts = {s: sum(r.severity == s for r in results) for s in SEVERITIES}
    lines.append(f"  {counts['pass']} pass, {counts['warning']} warning, {counts['error']} error")
    return "\n".join(lines)
