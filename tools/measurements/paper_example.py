"""The paper example (examples/paper_sim.toml): its six-law comparison, as the docs cite it."""

from __future__ import annotations

from pathlib import Path

import designer

ROOT = Path(__file__).resolve().parents[2]
PAPER_SIM = ROOT / "examples" / "paper_sim.toml"


def comparison() -> dict:
    """``designer simulate examples/paper_sim.toml --compare all``: every law's metrics, and the
    ratios the pages quote."""
    metrics = designer.load(PAPER_SIM).simulate("all").metrics
    ours, classical = metrics["ntsm_ude"], metrics["ntsm_ude_classical"]
    return {
        "laws": metrics,
        "classical_closer_steady": ours["max_abs_w_error_steady"] / classical["max_abs_w_error_steady"],
    }


MEASUREMENTS = {"paper_sim_comparison": comparison}


def discretisation() -> dict:
    """The high-accuracy reference of ``designer simulate`` (casadi RK4, 8 elements a sample) against
    the loop, on the paper scenario with its default RK4 plant and with forward Euler."""
    text = PAPER_SIM.read_text(encoding="utf-8")
    euler = text.replace("[simulation]\n", '[simulation]\nplant_solver = "euler"\nplant_substeps = 1\n', 1)
    run = {}
    for key, spec in (("rk4", text), ("euler", euler)):
        run[key] = designer.load(spec).simulate(reference=True).metrics["ntsm_ude"]["discretisation"]
    return run


MEASUREMENTS["paper_sim_discretisation"] = discretisation
