"""Named design checks: each one proves, measures or refutes a property of the spec's design.

Results, grades and formatting live in :mod:`designer.checks.results`; each law family's checks in
its own module (``ntsm_ude``, ``section_v``), registered in :data:`LAW_CHECKS`; the measured ones in
``measured``, the frequency-response and requirement ones in ``frequency``.
"""

from __future__ import annotations

from ..analysis import applies_to, linear_figures
from ..analysis.describing import harmonic_balance
from ..errors import DesignerError, SpecError
from ..ir import StepIR
from ..measured.robustness import Pending
from ..measured.robustness import start as start_measurement
from ..model import Model, law_model
from .common import common_checks, differentiator_check
from .custom import custom_checks
from .frequency import analysis_checks
from .measured import estimation_check, loop_check, loop_verdict
from .ntsm_ude import ntsm_ude_checks
from .results import EARNED, SEVERITIES, STATUSES, CheckResult, by_proof, format_results, worst
from .section_v import cftc_checks, fosm_checks, ftsmc_checks, ntsmc_checks, pid_checks

__all__ = ["run_checks", "CheckResult", "SEVERITIES", "STATUSES", "EARNED", "by_proof", "worst", "format_results",
           "LAW_CHECKS"]  # fmt: skip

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


def run_checks(model: Model, ir: StepIR | None = None, pending: Pending | None = None) -> list[CheckResult]:
    """Every check of the model's law, the measured battery, and the frequency-response checks.

    With a [differentiator], the law's proofs and its linear analysis run on the same design
    with an exact velocity (their subject is the law), while the battery runs the generated
    step -- differentiator and sensing path included -- and the differentiator has its own
    check.  ``ir`` is the model's lowered step when the caller has it already; ``pending`` the
    measurement :func:`designer.measured.robustness.start` started for it (else it starts here).
    The symbolic and linear checks are made while the battery runs.
    """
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
    results += _attempt(spec.law, f"the {spec.law} law's checks", lambda: list(LAW_CHECKS[spec.law](lm, verdict)), [])
    loop = verdict()
    battery, measured, points = pending.battery, cache["measured"], cache["points"]
    if measured is None:  # the battery was built but could not run: nothing measured to grade
        battery = None
    if loop is None:
        results.append(CheckResult("l.sim", "closed loop, measured", "error", status="unproven",
                                   message=f"UNPROVEN: the measured battery could not run ({pending.why})"))  # fmt: skip
    else:
        results.append(loop_check(loop))
        results.append(estimation_check(battery, measured, linear))
    results += _attempt("m", "the frequency-response and requirement checks",
                        lambda: analysis_checks(lm, results, linear, battery, measured, points, hb), [])
    if spec.differentiator is not None:
        results += _attempt("dif", "the differentiator check", lambda: [differentiator_check(model, battery)], [])
    return results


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
