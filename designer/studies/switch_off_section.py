"""The report's section on the switch-off experiment of Figs. 12-13 (the rig model, issue 16 item 3).

Built from the simulation's ``switch_off_decomposition`` (:mod:`designer.studies.switch_off`); absent
from specs without it (the nominal plant, no ``estimator_off_at``).
"""

from __future__ import annotations

from .switch_off import format_switch_off

__all__ = ["switch_off_sections", "SWITCH_OFF_TITLE", "SWITCH_OFF_NOTE"]

SWITCH_OFF_TITLE = "The switch-off experiment explained: which model terms make the offset and the sinusoid"
#: what the report says above the numbers
SWITCH_OFF_NOTE = (
    "With the estimator off the NTSM law alone holds the rig. e1 of the estimator-off phase is fitted by least "
    "squares to c0 + a sin(w t) + b cos(w t) at the reference's frequency (DC offset c0, the sinusoid's amplitude "
    "sqrt(a^2 + b^2); drift: a linear trend fitted beside, nonzero while the offset still moves), and the lumped w "
    "the estimator sees (acc - u, the design model x'' = u + w) to c + a_y y + a_x x; carried through the law "
    "linearised, c sets the DC and a_y, a_x the sinusoid (a valve that acts as a flow source makes |a_y| large: "
    "without u_n the law then needs an error of the reference's order to command the reference's velocity). The "
    "decomposition re-runs a shortened experiment with each model term switched off, each term alone and every "
    "term off (the overrides are run-time parameters of the one compiled loop); the search asks whether some set "
    "of the parameters the paper does not give reproduces the paper's roughly constant offset. The full numbers "
    "are in simulation/metrics.json under switch_off_decomposition."
)


def switch_off_sections(sim) -> list[dict]:
    """``[section]`` for :func:`designer.app.report.write_report` when ``sim`` has the
    decomposition's fits, else ``[]``."""
    doc = (sim or {}).get("switch_off_decomposition")
    if not doc or not doc.get("fit"):
        return []
    return [{"title": SWITCH_OFF_TITLE, "text": SWITCH_OFF_NOTE, "pre": format_switch_off(doc), "figures": ()}]
