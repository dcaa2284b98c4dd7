"""How long ``designer fit`` takes on the rig: five parameters from a 20 s log at Ts = 1e-4 s.

The log is the rig example's own closed loop (examples/pneumatic_rig.toml: the Richer-Hurmuzlu
cylinder with LuGre friction, its sensor noise and 16-bit ADC), 20 s at the spec's Ts, with the
five most uncertain parameters of its [uncertainty] table set away from the spec's values
(:data:`TRUTH`; the valve's gain enters the plant as v_half, the volts for full opening, since
input_gain is a knob of the sweep's loop and not a plant parameter).  The fit replays the
logged u open loop from the spec's values with ``--fit-initial``, one start, the Jacobian's
columns in two threads.  The aim is under 2 minutes on a 2-core machine.  Without ``--quick``
the numbers go to ``docs/measured/fit_rig.json`` and the generated block of docs/fit.md;
``--quick``: a 2 s log, nothing written.

    python benchmarks/fit_rig.py [--quick] [--starts N]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
from designer.engine import Loop
from designer.fit import fit, log_from_arrays
from designer.plants.pneumatic import initial_pressures
from designer.spec import load_spec

SPEC = ROOT / "examples" / "pneumatic_rig.toml"
MEASURED = ROOT / "docs" / "measured" / "fit_rig.json"
PAGE = ROOT / "docs" / "fit.md"
BEGIN, END = "<!-- fit_rig: begin (benchmarks/fit_rig.py writes this block) -->", "<!-- fit_rig: end -->"
#: the rig that makes the log: each of the five 10-25 % from the spec's value
TRUTH = {"v_half": 4.5, "mass": 1.8, "beta": 40.0, "f_coulomb": 10.0, "p_supply": 6.5e5}
SEED = 11


def measure(duration: float, starts: int) -> dict:
    spec = load_spec(SPEC)
    loop = Loop(spec)
    values = dict(spec.simulation.pneumatic, **TRUTH)
    world = dict(TRUTH)
    world["pa0"], world["pb0"] = initial_pressures(values)  # the log starts at rest, as the replay does
    rows = loop.run(loop.samples(duration), cols=("t", "u", "x_meas"), world=world, seed=SEED)
    log = log_from_arrays({"t": rows[:, 0], "u": rows[:, 1], "x": rows[:, 2]}, origin=f"rig, {duration:g} s")
    wall, cpu = time.perf_counter(), time.process_time()
    doc = fit(spec, log, params=",".join(TRUTH), fit_initial=True, starts=starts, loop=loop, threads=2)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    params = {k: {"truth": v, **{f: doc["params"][k][f] for f in ("value", "interval_95", "identifiable")}}
              for k, v in TRUTH.items()}  # fmt: skip
    covered = sum(1 for p in params.values() if p["identifiable"] and p["interval_95"][0] <= p["truth"] <= p["interval_95"][1])
    return {
        "spec": str(SPEC.relative_to(ROOT)), "duration_s": duration, "samples": log.rows, "starts": starts,
        "solver": doc["solver"]["method"], "runs": doc["solver"]["runs"], "wall_s": wall, "cpu_s": cpu,
        "cpu_s_per_run": cpu / doc["solver"]["runs"], "cores": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0], "params": params, "covered": covered,
        "residual_rms": doc["residual_rms"], "residual_rms_start": doc["residual_rms_start"],
        "noise_estimate": doc["noise_estimate"],
    }  # fmt: skip


def render(doc: dict) -> str:
    head = (f"`{doc['spec']}`, a {doc['duration_s']:g} s log ({doc['samples']} samples), five parameters and the "
            f"initial state, {doc['starts']} start (the spec's values): {doc['runs']} model runs in "
            f"{doc['wall_s']:.0f} s wall, {doc['cpu_s']:.0f} s of CPU ({doc['cpu_s_per_run']:.2f} s a run; "
            f"{doc['cores']} cores, 1-minute load average {doc['load_average_1min']:.1f} while it ran). "
            f"Residual rms {doc['residual_rms']:.3g} m (spec's values: {doc['residual_rms_start']:.3g} m); "
            f"{doc['covered']} of {len(doc['params'])} intervals cover the truth.")
    lines = [head,
             "",
             "| parameter | truth | fitted | 95 % interval |",
             "| --- | --- | --- | --- |"]  # fmt: skip
    for k, p in doc["params"].items():
        ci = p["interval_95"]
        shown = f"[{ci[0]:.6g}, {ci[1]:.6g}]" if ci else "not identifiable"
        lines.append(f"| {k} | {p['truth']:g} | {p['value']:.6g} | {shown} |" if p["value"] is not None else
                     f"| {k} | {p['truth']:g} | - | {shown} |")  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/fit_rig.py")
    ap.add_argument("--quick", action="store_true", help="a 2 s log; nothing written")
    ap.add_argument("--starts", type=int, default=1, help="starting points (default 1: the spec's values)")
    args = ap.parse_args(argv)
    doc = measure(2.0 if args.quick else 20.0, args.starts)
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
