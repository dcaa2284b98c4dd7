"""Named design checks: each one proves, measures or refutes a property of the spec's design.

Every result carries a **status** -- how the verdict was earned -- and a **severity** -- what
the user must do about it:

=================  ===========================================================================
status             meaning
=================  ===========================================================================
``proven``         an exact symbolic or exact-arithmetic argument on the spec's own objects
``measured``       the nonlinear sampled loop, on the stated runs of the measured battery
``unproven``       no argument and no measurement covers the claim
``violated``       the claim is refuted (proven false, or measured false)
``not_applicable`` the claim does not apply to this design
=================  ===========================================================================

Severity ``error`` is a violated condition, an unstable or cycling loop, a violated
requirement (generate refuses); ``warning`` asks for attention; ``pass`` is allowed only with
``proven``, ``measured`` or ``not_applicable`` -- an unproven claim is at best a warning.

A **conditional** proof -- exact, but under a hypothesis the design does not guarantee (the
reaching condition (17) assumes w_hat = w) -- keeps ``proven`` and lists its hypotheses in
``assumes`` (JSON ``"assumes": [...]``, empty for an unconditional result); its message states
them ("if w_hat = w").  A claim built on it is ``conditional``, never ``verified``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CheckResult", "SEVERITIES", "STATUSES", "EARNED", "by_proof", "worst", "format_results", "W_HAT_EXACT"]

SEVERITIES = ("pass", "warning", "error")
STATUSES = ("proven", "measured", "unproven", "violated", "not_applicable")
#: the statuses a passing check may have
EARNED = ("proven", "measured", "not_applicable")
#: the hypothesis of the paper's reaching and crossing arguments (12): the estimate is exact
W_HAT_EXACT = "w_hat = w"


@dataclass
class CheckResult:
    id: str  # "a" ... "l", or "l.sim": the letters, so the output reads like the paper
    title: str
    severity: str
    message: str
    data: dict = field(default_factory=dict)
    status: str = ""
    #: the hypotheses a proof rests on that the design does not guarantee (empty: unconditional)
    assumes: tuple = ()

    def __post_init__(self):
        self.assumes = tuple(self.assumes)
        if self.severity not in SEVERITIES:
            raise ValueError(f"check {self.id}: severity {self.severity!r}")
        if self.status not in STATUSES:
            raise ValueError(f"check {self.id}: status {self.status!r} (one of {', '.join(STATUSES)})")
        if self.severity == "pass" and self.status not in EARNED:
            raise ValueError(f"check {self.id}: a {self.status} claim cannot pass")

    @classmethod
    def from_dict(cls, d: dict) -> "CheckResult":
        """The inverse of :meth:`as_dict` (a cached result)."""
        return cls(d["id"], d["title"], d["severity"], d["message"], d["data"], status=d["status"],
                   assumes=tuple(d.get("assumes", ())))  # fmt: skip

    def as_dict(self):
        """The result as JSON-ready values (``designer check --json``'s entry)."""
        return {"id": self.id, "title": self.title, "severity": self.severity, "status": self.status,
                "assumes": list(self.assumes), "message": self.message, "data": self.data}  # fmt: skip


def by_proof(cid, title, ok, message, failure=None, data=None, fails="error", assumes=()) -> CheckResult:
    """The result of an exact argument: ``pass``/``proven`` when ``ok``, else ``fails``/``violated``
    with ``failure`` (default: the message) as the message.  ``assumes``: the hypotheses of a
    conditional proof (the message must state them)."""
    if ok:
        return CheckResult(cid, title, "pass", message, data or {}, status="proven", assumes=assumes)
    return CheckResult(cid, title, fails, message if failure is None else failure, data or {}, status="violated")


def worst(results) -> str:
    """The most severe severity of ``results`` (``pass`` for none)."""
    order = {s: i for i, s in enumerate(SEVERITIES)}
    return max((r.severity for r in results), key=order.__getitem__, default="pass")


def format_results(model, results) -> str:
    """The results as ``designer check`` prints them: one line per check, the counts last."""
    spec = model.spec
    lines = [f"{spec.name}: {model.parts.title}; Ts = {spec.sample_time:g} s"]
    width = max(len(r.id) for r in results) + 2
    for r in results:
        lines.append(f"  {r.severity:<7} {r.status:<14} {('(' + r.id + ')'):<{width}} {r.title}: {r.message}")
    counts = {s: sum(r.severity == s for r in results) for s in SEVERITIES}
    how = {s: sum(r.status == s for r in results) for s in STATUSES}
    lines.append(f"  {counts['pass']} pass, {counts['warning']} warning, {counts['error']} error "
                 f"({', '.join(f'{v} {k}' for k, v in how.items() if v)})")  # fmt: skip
    return "\n".join(lines)
