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

from ..util.terminal import WIDTH

__all__ = ["CheckResult", "SEVERITIES", "STATUSES", "EARNED", "by_proof", "worst", "format_results", "check_line", "shortened",
           "LINE_WIDTH", "W_HAT_EXACT"]

SEVERITIES = ("pass", "warning", "error")
STATUSES = ("proven", "measured", "unproven", "violated", "not_applicable")
#: the statuses a passing check may have
EARNED = ("proven", "measured", "not_applicable")
#: the hypothesis of the paper's reaching and crossing arguments (12): the estimate is exact
W_HAT_EXACT = "w_hat = w"


@dataclass
class CheckResult:
    """One check's verdict (``designer check --json``'s entry).

    Attributes
    ----------
    id : str
        ``"a"`` ... ``"l"``, ``"l.sim"``, ``"est"``, ...: the letters of the checks page.
    title : str
        What is checked, in a few words.
    severity : {"pass", "warning", "error"}
        What the user must do about it.
    message : str
        The evidence, in words and numbers.
    data : dict
        The evidence as JSON-ready values.
    status : {"proven", "measured", "unproven", "violated", "not_applicable"}
        How the verdict was earned.
    assumes : tuple of str
        The hypotheses of a conditional proof (empty: unconditional).
    headline : str
        The message's deciding number in a few words, for the one-line output (empty: the
        message, shortened).
    """

    id: str  # "a" ... "l", or "l.sim": the letters, so the output reads like the paper
    title: str
    severity: str
    message: str
    data: dict = field(default_factory=dict)
    status: str = ""
    #: the hypotheses a proof rests on that the design does not guarantee (empty: unconditional)
    assumes: tuple = ()
    #: the message's headline (its deciding number, in a few words) for the one-line output;
    #: empty: the message itself, shortened to whole statements
    headline: str = ""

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
                   assumes=tuple(d.get("assumes", ())), headline=d.get("headline", ""))  # fmt: skip

    def as_dict(self):
        """The result as JSON-ready values (``designer check --json``'s entry)."""
        return {"id": self.id, "title": self.title, "severity": self.severity, "status": self.status,
                "assumes": list(self.assumes), "message": self.message, "headline": self.headline,
                "data": self.data}  # fmt: skip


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


#: the default width of a printed check line (``--verbose`` prints the whole evidence): the
#: terminal's width every command keeps to
LINE_WIDTH = WIDTH
_ELLIPSIS = " ..."


def _cuts(text: str):
    """The positions where ``text`` may be cut so that what precedes is whole statements: after
    ``"; "``, ``": "`` or ``", "`` and before ``" ("``, outside brackets (a cut inside ``(1, 0)``
    would leave half a number pair)."""
    depth = 0
    for i, c in enumerate(text):
        if c in "([{":
            if depth == 0 and text[i - 1:i] == " " and (text[i - 2:i - 1].isalnum() or text[i - 2:i - 1] in ")%"):
                yield i - 1  # an aside "word (...)", not a value "= (1, 0)"
            depth += 1
        elif c in ")]}":
            depth = max(depth - 1, 0)
        elif depth == 0 and c in ";:," and text[i + 1:i + 2] == " ":
            yield i + (c != ",")  # keep ": " and "; " out of the cut text; a list's comma too


def shortened(text: str, width: int) -> str:
    """``text`` if it fits in ``width`` characters, else its longest prefix of whole statements
    (:func:`_cuts`) followed by `` ...``; a prefix, never a rewording, so that no number loses its
    qualifier mid-clause (a cut cannot fall between a bound and what it bounds)."""
    if len(text) <= width:
        return text
    room = width - len(_ELLIPSIS)
    fits = [i for i in _cuts(text) if i <= room]
    if not fits:  # a single statement longer than the line: cut at a space
        fits = [text.rfind(" ", 0, room)] if text.rfind(" ", 0, room) > 0 else [room]
    return text[:max(fits)].rstrip(" ;:,") + _ELLIPSIS


def check_line(r: CheckResult, width: int | None = LINE_WIDTH, id_width: int = 7) -> str:
    """One check as ``designer check`` prints it: severity, status, id, then the title and the
    headline (``width=None``: the whole message, as ``--verbose`` and the report give it)."""
    # status padded to 8: not_applicable, the one longer status, is rare and still fits the line
    head = f"  {r.severity:<7} {r.status:<{8 if width is not None else 14}} {('(' + r.id + ')'):<{id_width}} "
    text = f"{r.title}: {r.message}"
    if width is not None and len(head) + len(text) > width:
        text = shortened(f"{r.title}: {r.headline}" if r.headline else text, width - len(head))
    return head + text


def format_results(model, results, verbose: bool = False) -> str:
    """The results as ``designer check`` prints them: one line per check, the counts last; each
    line at most :data:`LINE_WIDTH` characters unless ``verbose`` (the whole evidence)."""
    spec = model.spec
    lines = [f"{spec.name}: {model.parts.title}; Ts = {spec.sample_time:g} s"]
    if not verbose:
        lines[0] = shortened(lines[0], LINE_WIDTH)
    width = max(len(r.id) for r in results) + 2
    for r in results:
        lines.append(check_line(r, None if verbose else LINE_WIDTH, width))
    if not verbose and any(len(ln) > LINE_WIDTH or ln.endswith(_ELLIPSIS) for ln in lines):
        lines.append("  (each line shortened to its headline: --verbose or --json for the whole evidence)")
    counts = {s: sum(r.severity == s for r in results) for s in SEVERITIES}
    how = {s: sum(r.status == s for r in results) for s in STATUSES}
    # the counts stay the last line (what a script or a page quoting the run reads)
    lines.append(f"  {counts['pass']} pass, {counts['warning']} warning, {counts['error']} error "
                 f"({', '.join(f'{v} {k}' for k, v in how.items() if v)})")  # fmt: skip
    return "\n".join(lines)
