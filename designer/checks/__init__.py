"""Named design checks: each one proves, measures or refutes a property of the spec's design.

Results, grades and formatting live in :mod:`designer.checks.results`; each law family's checks in
its own module (``ntsm_ude``, ``section_v``), registered in :data:`LAW_CHECKS`; the measured ones in
``measured``, the frequency-response and requirement ones in ``frequency``.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from ..analysis import applies_to, linear_figures
from ..analysis.core import analysis_settings_for
from ..analysis.describing import harmonic_balance
from ..errors import DesignerError
from ..ir import StepIR
from ..measured import Battery
from ..model import Model, law_model
from .common import common_checks, differentiator_check
from .frequency import analysis_checks
from .measured import estimation_check, loop_check, loop_verdict, margin_points, measured_robustness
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
}


def run_checks(model: Model, ir: StepIR | None = None) -> list[CheckResult]:
    """Every check of the model's law, the measured battery, and the frequency-response checks.

    With a [differentiator], the law's proofs and its linear analysis run on the same design
    with an exact velocity (their subject is the law), while the battery runs the generated
    step -- differentiator and sensing path included -- and the differentiator has its own
    check.  ``ir`` is the model's lowered step when the caller has it already.
    """
    spec = model.spec
    lm = law_model(spec) if spec.differentiator is not None else model
    freqs, amps = analysis_settings_for(spec)
    why = ""
    try:
        battery = Battery(spec, model, ir)
    except DesignerError as exc:  # no compiler, say: the measured claims stay unproven
        battery, why = None, " ".join(str(exc).split())[:400]

    def measure():  # in C with the GIL released: it runs while the proofs are made
        gains, delay = margin_points(battery, spec.requirements)
        measured, points = battery.run(freqs, amps, also=lambda pool: measured_robustness(battery, gains, delay, pool))
        return measured, loop_verdict(battery, measured), points

    with ThreadPoolExecutor(max_workers=1) as background:
        pending = background.submit(measure) if battery is not None else None

        def verdict():
            return pending.result()[1] if pending is not None else None

        # the work that needs no measurement first; (l) waits for the battery if it must
        results = common_checks(lm)
        linear = linear_figures(lm, full=False) if applies_to(spec) else None
        hb = harmonic_balance(lm) if linear is not None else None
        results += list(LAW_CHECKS[spec.law](lm, verdict))
        measured, loop, points = pending.result() if pending is not None else (None, None, None)
    if loop is None:
        results.append(CheckResult("l.sim", "closed loop, measured", "error", status="unproven",
                                   message=f"UNPROVEN: the measured battery could not run ({why})"))  # fmt: skip
    else:
        results.append(loop_check(loop))
        results.append(estimation_check(battery, measured, linear))
    results += analysis_checks(lm, results, linear, battery, measured, points, hb)
    if spec.differentiator is not None:
        results.append(differentiator_check(model, battery))
    return results
