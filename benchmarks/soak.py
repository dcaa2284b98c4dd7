"""Soak test (issue 6, item 6): 10^8 samples of the generated C closed loop -- 2.8 hours of rig
time at 10 kHz -- with the spec's bounded disturbance.  Not part of the test run.

    python benchmarks/soak.py                       # the paper example, 1e8 samples
    python benchmarks/soak.py examples/pneumatic_rig.toml --steps 1e7 --json
    python benchmarks/soak.py --quick               # 1e6 samples: what the test suite runs

The loop is the one `designer simulate` runs (<name>_sim.c: reference, true plant, forward Euler at
Ts) around the generated controller, driven by a dedicated C driver (templates/c/soak.c.jinja)
that keeps statistics instead of a log.  A spec without [simulation] gets a default scenario:
x_d = 0.08 sin(0.2 t), w = 0.5 + 0.3 sin(2 t) + 0.2 sin(7 t) (|w| <= 1).

Reported and checked:
* no non-finite value in any output, controller state or plant state, no fault;
* every controller state within +-state_max, and how often the clamp was reached;
* estimator drift: the mean of w_hat - w per window of --window samples, its least-squares trend
  over the run without the first window (per hour of rig time), and the first against the last
  tenth of the run;
* tracking: max |e1| over the last window against the first windows.
Exit status 0 when there is no non-finite value, no fault and no state at its bound.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from designer.codegen.c import BACKEND as C  # noqa: E402
from designer.engine import Loop  # noqa: E402
from designer.spec import load_spec, parse_spec  # noqa: E402
from designer.util.cc import STRICT, compiler  # noqa: E402

DEFAULT_SCENARIO = """
[simulation]
duration = 10.0
x0 = 0.0
y0 = 0.0
reference = "0.08*sin(0.2*t)"
disturbance = "0.5 + 0.3*sin(2*t) + 0.2*sin(7*t)"
"""


def soak(spec_path: Path, steps: int, window: int, work: Path) -> dict:
    spec = load_spec(spec_path)
    if spec.simulation is None:
        spec = parse_spec((spec.source + DEFAULT_SCENARIO).encode(), origin=str(spec_path))
    loop = Loop(spec, compile=False)  # the loop simulate runs, printed with the spec's numbers
    files = loop.print_sources()
    driver = C.tool("soak", loop.target())
    for name, text in {**files, **driver}.items():
        (work / name).write_text(text, encoding="utf-8")
    exe = work / f"{spec.name}_soak"
    # the driver includes <name>_sim.c; the controller's sources (and the ISR's, if the loop has it) link with it
    linked = [str(work / n) for n in C.file_names(spec.name, io=True) if n.endswith(".c") and n in files]
    cmd = [compiler(), *STRICT, f"-I{work}", "-o", str(exe), *(str(work / n) for n in driver), *linked,
           "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True)
    t0 = time.perf_counter()
    res = subprocess.run([str(exe), str(steps), str(window)], capture_output=True, text=True, check=True)
    seconds = time.perf_counter() - t0
    summary, windows = {}, []
    for line in res.stdout.splitlines():
        f = line.split()
        if f[0] == "S":
            summary[f[1]] = float(f[2])
        elif f[0] == "W":
            windows.append([float(v) for v in f[1:]])
    w = np.array(windows)  # index, t_end, mean err, mean |err|, max |err|, mean |e1|, max |e1|
    t_mid = w[:, 1] - 0.5 * window * spec.sample_time
    # the trend leaves out the first window (the start-up transient from the initial error)
    slope = float(np.polyfit(t_mid[1:], w[1:, 2], 1)[0]) if len(w) > 3 else 0.0
    tenth = max(1, len(w) // 10)
    states = [k[len("max_abs_"):] for k in summary if k.startswith("max_abs_") and k[8:] not in ("x", "y", "u")]
    return {
        "spec": str(spec_path),
        "name": spec.name,
        "steps": int(summary["steps"]),
        "rig_hours": steps * spec.sample_time / 3600.0,
        "seconds": seconds,
        "steps_per_second": steps / seconds,
        "nonfinite": int(summary["nonfinite"]),
        "faults": int(summary["faults"]),
        "samples_with_a_state_at_its_bound": int(summary["clamped"]),
        "state_max": summary["state_max"],
        "max_abs_state": {s: summary[f"max_abs_{s}"] for s in states},
        "max_abs_x": summary["max_abs_x"],
        "max_abs_y": summary["max_abs_y"],
        "max_abs_u": summary["max_abs_u"],
        "windows": len(w),
        "window_samples": window,
        "estimator_error_mean_first_tenth": float(w[:tenth, 2].mean()),
        "estimator_error_mean_last_tenth": float(w[-tenth:, 2].mean()),
        "estimator_abs_error_mean_first_tenth": float(w[:tenth, 3].mean()),
        "estimator_abs_error_mean_last_tenth": float(w[-tenth:, 3].mean()),
        "estimator_abs_error_max_first_tenth": float(w[:tenth, 4].max()),
        "estimator_abs_error_max_last_tenth": float(w[-tenth:, 4].max()),
        "estimator_error_trend_per_hour": slope * 3600.0,
        "max_abs_e1_first_window": float(w[0, 6]),
        "max_abs_e1_first_tenth_after_first_window": float(w[1 : tenth + 1, 6].max()) if len(w) > 1 else 0.0,
        "max_abs_e1_last_tenth": float(w[-tenth:, 6].max()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--steps", type=float, default=1e8)
    ap.add_argument("--window", type=float, default=1e6, help="samples per statistics window (default 1e6 = 100 s)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="1e6 samples in windows of 1e5 (what the test suite runs)")
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.window = 1e6, 1e5
    with tempfile.TemporaryDirectory(prefix="designer-soak-") as work:
        doc = soak(Path(args.spec), int(args.steps), int(args.window), Path(work))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"soak {doc['name']}: {doc['steps']:.3g} samples ({doc['rig_hours']:.2f} h at Ts) in "
              f"{doc['seconds']:.1f} s ({doc['steps_per_second']:.3g} samples/s)")  # fmt: skip
        print(f"  non-finite samples {doc['nonfinite']}, faults {doc['faults']}, samples with a state at "
              f"+-state_max {doc['samples_with_a_state_at_its_bound']} (state_max {doc['state_max']:g})")  # fmt: skip
        print("  max |state|: " + ", ".join(f"{k} {v:.4g}" for k, v in doc["max_abs_state"].items())
              + f"; plant max |x| {doc['max_abs_x']:.4g}, |y| {doc['max_abs_y']:.4g}; max |u| {doc['max_abs_u']:.4g}")
        print(f"  estimator w_hat - w, mean per {doc['window_samples']:.3g}-sample window: first tenth "
              f"{doc['estimator_error_mean_first_tenth']:.3e}, last tenth {doc['estimator_error_mean_last_tenth']:.3e}; "
              f"trend {doc['estimator_error_trend_per_hour']:.3e} per hour")  # fmt: skip
        print(f"  |w_hat - w|: mean {doc['estimator_abs_error_mean_first_tenth']:.4g} -> "
              f"{doc['estimator_abs_error_mean_last_tenth']:.4g}, max {doc['estimator_abs_error_max_first_tenth']:.4g}"
              f" -> {doc['estimator_abs_error_max_last_tenth']:.4g} (first -> last tenth)")  # fmt: skip
        print(f"  tracking max |e1|: first window {doc['max_abs_e1_first_window']:.4g}, rest of the first tenth "
              f"{doc['max_abs_e1_first_tenth_after_first_window']:.4g}, last tenth {doc['max_abs_e1_last_tenth']:.4g}")
    ok = doc["nonfinite"] == 0 and doc["faults"] == 0 and doc["samples_with_a_state_at_its_bound"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
