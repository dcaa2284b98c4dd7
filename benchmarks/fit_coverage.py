"""Do ``designer fit``'s 95 % intervals cover the truth?  Seeded synthetic logs of a small plant.

The plant is examples/calibration/small_axis.toml's (x'' = -ks x - c x' + b u, the 16-bit ADC
of its [io] and its 0.5 mV sensor noise); each repetition logs 20 s of its closed loop at the
spec's Ts with the true values of :data:`TRUTH` and its own noise seed, and fits ks, c, b (and
the initial state, ``--fit-initial``) from the spec's assumed values.  An interval that is
right covers the truth in 95 % of the repetitions; the goal is at least 90 of 100 for every
parameter, and the rms of (fit - truth)/std error within :data:`Z_RMS` (the script exits 1 otherwise).  Without ``--quick`` the numbers go to ``docs/measured/fit_coverage.json`` and the
generated block of docs/fit.md; ``--quick``: 30 repetitions, nothing written (the test runs it).

    python benchmarks/fit_coverage.py [--quick] [--repetitions N]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
from designer.engine import Loop
from designer.fit import fit, log_from_arrays
from designer.spec import load_spec

SPEC = ROOT / "examples" / "calibration" / "small_axis.toml"
MEASURED = ROOT / "docs" / "measured" / "fit_coverage.json"
PAGE = ROOT / "docs" / "fit.md"
BEGIN, END = "<!-- fit_coverage: begin (benchmarks/fit_coverage.py writes this block) -->", "<!-- fit_coverage: end -->"
#: the plant that makes the logs (the spec's values are the fit's starts)
TRUTH = {"ks": 4.0, "c": 1.6, "b": 2.1}
#: seconds of each log
DURATION = 20.0
#: the goal: covered in at least this share of the repetitions, per parameter
GOAL = 0.90
#: the rms of (fit - truth)/std error the intervals' width must give (1 for intervals that are right)
Z_RMS = (0.7, 1.3)


def measure(repetitions: int) -> dict:
    """Fit ``repetitions`` seeded logs; the coverage and the fits' times."""
    spec = load_spec(SPEC)
    loop = Loop(spec)
    n = loop.samples(DURATION)
    covered = {k: 0 for k in TRUTH}
    identifiable = {k: 0 for k in TRUTH}
    seconds, z = [], {k: [] for k in TRUTH}
    for rep in range(repetitions):
        rows = loop.run(n, cols=("t", "u", "x_meas"), world=TRUTH, seed=1_000_003 * (rep + 1))
        log = log_from_arrays({"t": rows[:, 0], "u": rows[:, 1], "x": rows[:, 2]}, origin=f"seed {rep}")
        t0 = time.perf_counter()
        doc = fit(spec, log, fit_initial=True, loop=loop, threads=1)
        seconds.append(time.perf_counter() - t0)
        for k, truth in TRUTH.items():
            e = doc["params"][k]
            if not e["identifiable"]:
                continue
            identifiable[k] += 1
            lo, hi = e["interval_95"]
            covered[k] += lo <= truth <= hi
            z[k].append((e["value"] - truth) / e["std_error"])
    return {
        "spec": str(SPEC.relative_to(ROOT)),
        "truth": TRUTH,
        "duration_s": DURATION,
        "samples": n,
        "repetitions": repetitions,
        "identifiable": identifiable,
        "covered": covered,
        "coverage": {k: covered[k] / repetitions for k in TRUTH},
        "z_rms": {k: math.sqrt(sum(v * v for v in z[k]) / len(z[k])) if z[k] else None for k in TRUTH},
        "goal": GOAL,
        # the goal, and intervals neither too wide nor too narrow: (fit - truth)/std error has an rms near 1
        "ok": all(covered[k] >= GOAL * repetitions and z[k] and Z_RMS[0] < math.sqrt(sum(v * v for v in z[k]) / len(z[k]))
                  < Z_RMS[1] for k in TRUTH),
        "seconds_per_fit": {"mean": sum(seconds) / len(seconds), "max": max(seconds)},
    }


def render(doc: dict) -> str:
    """The generated block of docs/fit.md."""
    head = (f"{doc['repetitions']} seeded logs of {doc['duration_s']:g} s ({doc['samples']} samples each) of "
            f"`{doc['spec']}` at ks = {doc['truth']['ks']:g}, c = {doc['truth']['c']:g}, b = {doc['truth']['b']:g}; "
            f"one fit {doc['seconds_per_fit']['mean']:.2f} s on average (at most {doc['seconds_per_fit']['max']:.2f} s).")
    lines = [head,
             "",
             "| parameter | identifiable | 95 % interval covers the truth | rms of (fit - truth)/std error |",
             "| --- | --- | --- | --- |"]  # fmt: skip
    for k in doc["truth"]:
        zr = doc["z_rms"][k]
        lines.append(f"| {k} | {doc['identifiable'][k]} of {doc['repetitions']} | {doc['covered'][k]} of "
                     f"{doc['repetitions']} | {'-' if zr is None else format(zr, '.3f')} |")  # fmt: skip
    return "\n".join(lines)


def write_block(text: str) -> None:
    page = PAGE.read_text(encoding="utf-8")
    start, end = page.index(BEGIN) + len(BEGIN), page.index(END)
    PAGE.write_text(page[:start] + "\n" + text + "\n" + page[end:], encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/fit_coverage.py")
    ap.add_argument("--quick", action="store_true", help="30 repetitions; nothing written")
    ap.add_argument("--repetitions", type=int, help="repetitions (default 100, --quick 30)")
    args = ap.parse_args(argv)
    reps = args.repetitions or (30 if args.quick else 100)
    doc = measure(reps)
    print(render(doc))
    if not args.quick:
        MEASURED.parent.mkdir(parents=True, exist_ok=True)
        MEASURED.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        write_block(render(doc))
        print(f"wrote {MEASURED.relative_to(ROOT)} and the block of {PAGE.relative_to(ROOT)}")
    return 0 if doc["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
