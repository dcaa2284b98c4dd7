"""The measured battery on the designs docs/checks.md quotes: the paper example (p/q = 5/3,
Ts = 1e-4) at the gains the paper's text suggests.

``checks_text_designs``: for each design, battery (a) on the nominal world -- the runs of check
(l.sim), from every ``[check]`` initial error, with the actuator limits -- and the largest
sustained cycle they end on; for rho = 50, T = 0.01, k = 2 (which converges) also
``designer analyze`` on it: the measured margins beside the frozen linearisation's.
"""

from __future__ import annotations

from pathlib import Path

import designer
from designer.analysis.core import jsonable
from designer.measured import Battery

ROOT = Path(__file__).resolve().parents[2]
PAPER_SIM = ROOT / "examples" / "paper_sim.toml"

#: the paper example's p/q = 5/3 at the gains the text suggests
DESIGNS = {
    "rho2_k0.5": {"rho": 2.0, "T": 0.01, "k": 0.5},
    "rho50_k0.5": {"rho": 50.0, "T": 0.01, "k": 0.5},
    "rho50_k1": {"rho": 50.0, "T": 0.01, "k": 1.0},
    "rho50_k2": {"rho": 50.0, "T": 0.01, "k": 2.0},
}
#: the design whose margins the page quotes
MARGINS_OF = "rho50_k2"


def _battery(design) -> dict:
    runs = [r.as_dict() for r in Battery(design.spec).initial_error_runs()]
    cycles = [r for r in runs if r["kind"] == "limit cycle"]
    worst = max(cycles, key=lambda r: r["amplitude"]) if cycles else None
    return {"runs": runs, "cycles": len(cycles), "largest_cycle": worst}


def text_designs() -> dict:
    """Battery (a) on each design the paper's text suggests, and ``designer analyze`` on the one
    that converges (rho = 50, T = 0.01, k = 2)."""
    base = designer.load(PAPER_SIM)
    out = {"designs": {}}
    for name, changes in DESIGNS.items():
        d = base.with_params(**changes)
        entry = {"params": changes, **_battery(d)}
        if name == MARGINS_OF:
            a = jsonable(d.analyze())
            sweep = a["linearisation"].get("frozen_sweep") or []
            unstable = [s["e2"] for s in sweep if not s["stable"]]
            entry.update({
                "analysis": a,
                "gain_margin_measured_lower": a["gain_margin_measured_lower"],
                # the input gain may drop by this fraction before the measured loop stops holding
                "input_gain_drop_held": 1.0 - a["gain_margin_measured_lower"],
                "gain_margin_frozen_lower": a["gain_margin_lower"],
                "frozen_sweep_unstable_e2": unstable,
                "frozen_sweep_unstable_min": min(unstable) if unstable else None,
                "frozen_sweep_unstable_max": max(unstable) if unstable else None,
                "describing_function_cycles": len(a["describing_function"].get("cycles", [])),
            })  # fmt: skip
        out["designs"][name] = entry
    return out


MEASUREMENTS = {"checks_text_designs": text_designs}
