"""The rig example calibrated to the paper's Section VI statements (``designer fit`` with ``[fit.targets]``).

The paper states two things about the rig's experiment (Figs. 12-15): with the estimator the
error settles within the 2 mm band, and with the estimator switched off at 30 s "the performance
of the closed-loop system decreases to a position error e1 of -0.0065 meters approximately" -- a
roughly constant offset.  As targets (:data:`TARGETS`): the estimator-off DC -6.5 mm +- 1 mm, the
estimator-off sinusoid 0 +- 1.6 mm (a quarter of the DC: designer.studies.switch_off's MATCH),
the estimator-on e1 RMS 0 +- 2 mm (the band).  The parameters (:data:`PARAMS`) are those the
paper does not give and that move a constant error: the valve's true null ``v_centre`` (the
board's 5 V may miss it), its volts for full opening ``v_half`` (the valve's gain) and the
Coulomb friction.  The spec's own 60 s scenario, :data:`STARTS` starts.  Without ``--quick`` the
result goes to ``docs/measured/fit_rig_targets.json`` and the generated block of docs/fit.md;
``--quick``: a 6 s scenario (estimator off at 3 s), one start, nothing written.

    python benchmarks/fit_rig_targets.py [--quick] [--starts N]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from designer.fit import fit
from designer.spec import load_spec, parse_spec
from designer.spec.edit import edited_text
from designer.util.numbers import number

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "pneumatic_rig.toml"
MEASURED = ROOT / "docs" / "measured" / "fit_rig_targets.json"
PAGE = ROOT / "docs" / "fit.md"
BEGIN, END = ("<!-- fit_rig_targets: begin (benchmarks/fit_rig_targets.py writes this block) -->",
              "<!-- fit_rig_targets: end -->")  # fmt: skip
TARGETS = {
    "estimator_off_mean_error": {"value": -0.0065, "tolerance": 0.001},
    "estimator_off_amplitude": {"value": 0.0, "tolerance": 0.0016},
    "estimator_on_rms": {"value": 0.0, "tolerance": 0.002},
}
PARAMS = ("v_centre", "v_half", "f_coulomb")
#: v_centre within +-0.5 V of the board's 5 V centre (a proportional valve's null is adjusted close to it)
BOUNDS = {"v_centre": (4.5, 5.5), "v_half": (1.0, 20.0), "f_coulomb": (2.0, 40.0)}
STARTS = 2


def target_spec(quick: bool):
    base = load_spec(SPEC)
    changes = {"fit.params": list(PARAMS), **{f"fit.targets.{k}": v for k, v in TARGETS.items()}}
    if quick:
        changes.update({"simulation.duration": 6.0, "simulation.estimator_off_at": 3.0, "simulation.settle_time": 1.0})
    return parse_spec(edited_text(base.source, changes, "benchmarks/fit_rig_targets.py").encode("utf-8"),
                      origin="pneumatic_rig + [fit.targets]")  # fmt: skip


def measure(quick: bool, starts: int) -> dict:
    spec = target_spec(quick)
    t0 = time.perf_counter()
    doc = fit(spec, None, bounds=BOUNDS, starts=starts, threads=2)
    pub = {k: v for k, v in doc.items() if not k.startswith("_")}
    return {"spec": str(SPEC.relative_to(ROOT)), "targets_stated": TARGETS, "bounds": BOUNDS, "starts": starts,
            "seconds": time.perf_counter() - t0, "duration_s": spec.simulation.duration, "fit": pub}  # fmt: skip


def render(doc: dict) -> str:
    f = doc["fit"]
    met = all(abs(t["fitted"] - t["value"]) <= t["tolerance"] for t in f["targets"].values() if t["fitted"] is not None)
    lines = [(f"`{doc['spec']}` with `[fit] params = {list(PARAMS)}` and the targets below, bounds "
              + ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in doc["bounds"].items())
              + f"; {doc['starts']} starts, {f['solver']['runs']} runs of the {doc['duration_s']:g} s scenario in "
              f"{doc['seconds']:.0f} s. Residual rms {f['residual_rms']:.3g} tolerances (at the spec's values "
              f"{f['residual_rms_start']:.3g}): " + ("every target met within its tolerance." if met else
                                                      "not every target is met within its tolerance.")),
             "", "| target | stated | tolerance | model, spec's values | model, fitted |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for k, t in f["targets"].items():
        lines.append(f"| {k} | {t['value']:g} | {t['tolerance']:g} | {_g(t['start'])} | {_g(t['fitted'])} |")
    lines += ["", "| parameter | spec's value | calibrated | 95 % interval | identifiable |", "| --- | --- | --- | --- | --- |"]
    for k, e in f["params"].items():
        ci = e["interval_95"]
        shown = e["value"] if e["identifiable"] else e.get("calibrated")
        lines.append(f"| {k} | {e['start']:g} | {_g(shown)} | {f'[{ci[0]:.4g}, {ci[1]:.4g}]' if ci else '-'} | "
                     f"{'yes' if e['identifiable'] else 'no'} |")  # fmt: skip
    return "\n".join(lines)


def _g(x):
    return number(x)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/fit_rig_targets.py")
    ap.add_argument("--quick", action="store_true", help="a 6 s scenario, one start; nothing written")
    ap.add_argument("--starts", type=int, default=STARTS)
    args = ap.parse_args(argv)
    doc = measure(args.quick, 1 if args.quick else args.starts)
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
