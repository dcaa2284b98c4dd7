"""Named design checks: each one proves, measures or refutes a property of the spec's design.

Results, grades and formatting live in :mod:`designer.checks.results`; each law family's checks in
its own module (``ntsm_ude``, ``section_v``), registered in :data:`LAW_CHECKS`; the measured ones in
``measured``, the frequency-response and requirement ones in ``frequency``.
"""

from __future__ import annotations

import json

from ..errors import DesignerError, SpecError
from ..ir import StepIR
from ..lowering import lower
from ..measured.robustness import RESULTS_CACHE, Pending, results_key
from ..measured.robustness import start as start_measurement
from ..model import Model, law_model
from ..util.cache import json_cached
from .common import common_checks, differentiator_check
from .custom import custom_checks
from .domain import domain_check
from .measured import combine_worlds, estimation_check, loop_check, loop_verdict
from .ntsm_ude import ntsm_ude_checks
from .results import EARNED, SEVERITIES, STATUSES, CheckResult, by_proof, format_results, worst
from .section_v import cftc_checks, fosm_checks, ftsmc_checks, ntsmc_checks, pid_checks

__all__ = [
    "EARNED",
    "LAW_CHECKS",
    "SEVERITIES",
    "STATUSES",
    "CheckResult",
    "by_proof",
    "checked",
    "format_results",
    "law_checks",
    "no_checks",
    "run_checks",
    "worst",
]  # fmt: skip

#: law key -> its own checks, ``f(model, verdict) -> [CheckResult]`` (``verdict``: battery (a))
LAW_CHECKS = {
    "ntsm_ude": ntsm_ude_checks,
    "fosm": fosm_checks,
    "ntsmc": ntsmc_checks,
    "pid": pid_checks,
    "ftsmc": ftsmc_checks,
    "cftc": cftc_checks,
    "custom": custom_checks,
}


def no_checks(model: Model, verdict=None) -> list[CheckResult]:
    """The own checks of a law whose theory has none registered: none.  The measured battery, the
    margin points and the requirements judge it as they judge every law."""
    return []


def law_checks(law: str):
    """The law's own checks, ``f(model, verdict) -> [CheckResult]`` (:data:`LAW_CHECKS`; a law
    registered without any gets :func:`no_checks`)."""
    return LAW_CHECKS.get(law, no_checks)


def run_checks(model: Model, ir: StepIR | None = None, pending: Pending | None = None) -> list[CheckResult]:
    """Every check of the model's law, the measured battery, and the frequency-response checks.

    With a [differentiator], the law's proofs and its linear analysis run on the same design
    with an exact velocity (their subject is the law), while the battery runs the generated
    step -- differentiator and sensing path included -- and the differentiator has its own
    check.  ``ir`` is the model's lowered step when the caller has it already; ``pending`` the
    measurement :func:`designer.measured.robustness.start` started for it (else it starts here).
    The symbolic and linear checks are made while the battery runs.
    """
    # the linear analysis (python-control, scipy.signal: seconds to import) is loaded when checks
    # are made, not when results are read back from the cache (designer generate after check)
    from ..analysis import applies_to, linear_figures
    from ..analysis.describing import harmonic_balance
    from .frequency import analysis_checks

    spec = model.spec
    lm = law_model(spec) if spec.differentiator is not None else model
    if pending is None:
        pending = start_measurement(spec, model, ir)
    cache = {}

    def verdict():  # (l) waits for battery (a) only if it must
        if "loop" not in cache:
            cache["measured"], cache["points"] = pending.result()
            battery = pending.battery
            ran = battery is not None and cache["measured"] is not None
            cache["loop"] = loop_verdict(battery, cache["measured"]) if ran else None
        return cache["loop"]

    results = _attempt("a", "the compensation and g", lambda: common_checks(lm), [])
    linear = _attempt("lin", "the linear analysis", lambda: linear_figures(lm, full=False), None, results) \
        if applies_to(spec) else None
    hb = _attempt("df", "the describing function", lambda: harmonic_balance(lm), None, results) \
        if linear is not None else None
    results += _attempt(spec.law, f"the {spec.law} law's checks", lambda: list(law_checks(spec.law)(lm, verdict)), [])
    # the generated step itself (differentiator included), on the inputs verify will drive it with
    results += _attempt("dom", "the step on verify's inputs",
                        lambda: [domain_check(model, ir if ir is not None else lower(model))], [])
    loop = verdict()
    battery, measured, points = pending.battery, cache["measured"], cache["points"]
    if measured is None:  # the battery was built but could not run: nothing measured to grade
        battery = None
    if loop is None:
        results.append(CheckResult("l.sim", "closed loop, measured", "error", status="unproven",
                                   message=f"UNPROVEN: the measured battery could not run ({pending.why})"))  # fmt: skip
    else:
        # (l.sim) and (est) on every declared world (the other worlds unperturbed); the linear
        # figures beside (est) are the nominal model's
        others = [(b, loop_verdict(b, b.measured)) for b in pending.other_worlds() if b.measured is not None]
        results.append(combine_worlds([(battery.world, loop_check(loop))]
                                      + [(b.world, loop_check(v)) for b, v in others]))  # fmt: skip
        results.append(combine_worlds([(battery.world, estimation_check(battery, measured, linear))]
                                      + [(b.world, estimation_check(b, b.measured)) for b, _ in others]))  # fmt: skip
    results += _attempt("m", "the frequency-response and requirement checks",
                        lambda: analysis_checks(lm, results, linear, battery, measured, points, hb), [])
    if spec.differentiator is not None:
        results += _attempt("dif", "the differentiator check", lambda: [differentiator_check(model, battery)], [])
    return results


def checked(model: Model, ir: StepIR | None = None, pending: Pending | None = None) -> list[CheckResult]:
    """:func:`run_checks`' results for the model's spec, from the cache when this code checked the
    same spec bytes on this compiler and C library before
    (:func:`designer.measured.robustness.results_key`): ``designer generate`` after ``designer
    check`` of an unchanged spec checks nothing again.  ``pending`` (the battery already started)
    is used only when the results are not in the cache.  Every result goes through its JSON form
    either way, so a result read back is the result computed."""

    def compute():
        return json.loads(json.dumps([r.as_dict() for r in run_checks(model, ir, pending=pending)], default=float))

    return [CheckResult.from_dict(d) for d in json_cached(RESULTS_CACHE, results_key(model.spec), compute)]


def _attempt(cid: str, what: str, compute, default, results=None):
    """``compute()``, or -- when it cannot be carried out on this design (an overflow, a singular
    matrix, a sympy limitation) -- ``default``, with an ``unproven`` error result saying why
    (appended to ``results``, or returned in the list of results when ``default`` is a list).
    A check that cannot be made is never a traceback and never a pass."""
    try:
        return compute()
    except (DesignerError, SpecError):
        raise
    except Exception as exc:  # noqa: BLE001 -- any failure of the mathematics, reported as such
        why = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
        res = CheckResult(cid, f"{what}: not carried out", "error", status="unproven",
                          message=f"UNPROVEN: {what} could not be carried out on this design ({why})")  # fmt: skip
        if isinstance(default, list):
            return [res]
        if results is not None:
            results.append(res)
        return default
