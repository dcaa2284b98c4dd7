"""Which unknowns decide the rig's result: ``designer sweep --sensitivity`` on the rig example.

The rig example (examples/pneumatic_rig.toml) with its ``[uncertainty]`` table replaced by the
unknowns issue 27 names -- the valve's gain (``input_gain``, a factor on the 0.003 V per unit of
u), the Coulomb and breakaway friction, the spool's dead band (``overlap``, log-uniform over
decades) and the seal leakage (``c_leak``, log-uniform) -- and the filter's T as a grid range;
the scenario shortened to :data:`DURATION` s with the estimator on (what every sweep runs).
Morris (:data:`TRAJECTORIES` trajectories, D + 1 runs each) on two local Dask workers.  p/q is
structural (a spec per level) and not a factor here.  Without ``--quick`` the numbers go to
``docs/measured/rig_sensitivity.json`` and the generated block of docs/fit.md; ``--quick``: 2
trajectories of a 1 s scenario in-process, nothing written.

    python benchmarks/rig_sensitivity.py [--quick] [--trajectories N] [--workers W]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from designer.spec import load_spec, parse_spec
from designer.spec.edit import edited_text
from designer.sweep import sweep

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "pneumatic_rig.toml"
MEASURED = ROOT / "docs" / "measured" / "rig_sensitivity.json"
PAGE = ROOT / "docs" / "fit.md"
BEGIN, END = "<!-- rig_sensitivity: begin (benchmarks/rig_sensitivity.py writes this block) -->", "<!-- rig_sensitivity: end -->"
#: the factors: [uncertainty] entries (their laws) and the grid range of the filter's T
UNCERTAINTY = {
    "input_gain": {"min": 0.5, "max": 3.0},
    "f_coulomb": {"min": 2.0, "max": 16.0},
    "f_static": {"min": 2.0, "max": 24.0},
    "overlap": {"min": 0.001, "max": 0.05, "log": True},
    "c_leak": {"min": 4e-12, "max": 4e-10, "log": True},
}
GRID = ("T=0.005:0.03:2",)
DURATION = 20.0
TRAJECTORIES = 12
#: the metrics the page's table shows (the sweep's names): the tracking error, its peak, the valve's chatter
SHOWN = ("l2", "max_abs_e1", "tv_u_per_s")


def rig_spec(duration: float):
    base = load_spec(SPEC)
    changes = {"simulation.duration": duration, "simulation.estimator_off_at": None}
    changes.update({f"uncertainty.{e.name}": None for e in base.uncertainty.entries})  # the example's table out
    changes.update({f"uncertainty.{n}": law for n, law in UNCERTAINTY.items()})
    return parse_spec(edited_text(base.source, changes, "benchmarks/rig_sensitivity.py").encode("utf-8"),
                      origin="rig_sensitivity")  # fmt: skip


def measure(trajectories: int, duration: float, workers: int) -> dict:
    spec = rig_spec(duration)
    t0 = time.perf_counter()
    doc = sweep(spec, trajectories, seed=1, grid=GRID, workers=workers, progress=False, sensitivity_method="morris")
    return {"spec": str(SPEC.relative_to(ROOT)), "duration_s": duration, "trajectories": trajectories,
            "grid": list(GRID), "uncertainty": UNCERTAINTY, "seconds": time.perf_counter() - t0,
            "engine": doc["engine"], "sensitivity": doc["sensitivity"],
            "sensitivity_design": doc["sensitivity_design"],
            "stable_fraction": next(iter(doc["laws"].values()))["stable_fraction"]}  # fmt: skip


def render(doc: dict) -> str:
    info = doc["sensitivity_design"]
    lines = [(f"Morris, {doc['trajectories']} trajectories ({info['runs']} runs of the {doc['duration_s']:g} s "
              f"scenario, estimator on) in {doc['seconds']:.0f} s on {doc['engine']['workers']} worker(s); "
              f"{doc['stable_fraction']:.0%} of the runs settled in the band. Factors: "
              + "; ".join(f"{n} ({v['law']})" for n, v in info["factors"].items()) + "."),
             "", ("mu* +- its 95 % interval (sigma), in the metric's unit per factor range (a log factor: per its "
                  "range of ln v):"), ""]  # fmt: skip
    shown = [m for m in SHOWN if m in doc["sensitivity"]]
    lines.append("| factor | " + " | ".join(shown) + " |")
    lines.append("| --- |" + " --- |" * len(shown))
    for name in info["factors"]:
        cells = []
        for m in shown:
            v = doc["sensitivity"][m][name]
            cells.append(f"{v['mu_star']:.3g} +- {v['mu_star_conf']:.2g} ({v['sigma']:.3g})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    ranked = {m: max(doc["sensitivity"][m], key=lambda n: doc["sensitivity"][m][n]["mu_star"]) for m in shown}
    lines += ["", "Largest mu*: " + "; ".join(f"{m}: {n}" for m, n in ranked.items()) + "."]
    # a factor shown to matter: its mu*'s interval excludes 0 (with few trajectories a large mu* whose
    # interval holds 0 comes from a few runs, e.g. those that lose the loop, and is not resolved)
    resolved = {m: [n for n, v in doc["sensitivity"][m].items() if v["mu_star"] - v["mu_star_conf"] > 0] for m in shown}
    lines.append("Resolved (mu* interval above 0): " + "; ".join(f"{m}: {', '.join(r) or 'none'}"
                                                              for m, r in resolved.items()) + ".")  # fmt: skip
    skipped = info["skipped_metrics"]
    if skipped:
        lines.append("Not analysed: " + "; ".join(f"{m} ({why})" for m, why in skipped.items()) + ".")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/rig_sensitivity.py")
    ap.add_argument("--quick", action="store_true", help="2 trajectories of a 1 s scenario; nothing written")
    ap.add_argument("--trajectories", type=int, default=TRAJECTORIES)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    doc = measure(2 if args.quick else args.trajectories, 1.0 if args.quick else DURATION,
                  1 if args.quick else args.workers)  # quick: in-process, no cluster to start
    text = render(doc)
    print(text)
    if not args.quick:
        MEASURED.parent.mkdir(parents=True, exist_ok=True)
        MEASURED.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        page = PAGE.read_text(encoding="utf-8")
        start, end = page.index(BEGIN) + len(BEGIN), page.index(END)
        PAGE.write_text(page[:start] + "\n" + text + "\n" + page[end:], encoding="utf-8")
        print(f"wrote {MEASURED.relative_to(ROOT)} and the block of {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
