"""Write examples/calibration/small_axis_log.csv: the tutorial's "rig log", made by the model itself.

    python tools/make_calibration_log.py          # rewrite the log, then measure the tutorial's fit
    python tools/make_calibration_log.py --check  # exit 1 when the committed log differs

After writing the log it runs the tutorial's ``designer fit`` on it and writes the result to
docs/measured/fit_tutorial.json and the generated block of docs/fit.md (the page's numbers are
never typed by hand).

The "real" axis is examples/calibration/small_axis.toml's own closed loop at the parameter values
of :data:`TRUTH` (the spec's are the assumed ones), with the spec's sensor noise and 16-bit ADC;
the log holds what a rig would record -- the time, the controller's command and the measured
position -- under the column names a data logger might use (``designer fit --columns``).
A tool of the repository, not part of the installed package.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from designer.cli import main as designer
from designer.engine import Loop
from designer.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "examples" / "calibration" / "small_axis.toml"
LOG = ROOT / "examples" / "calibration" / "small_axis_log.csv"
#: the "real" axis: the values designer fit should recover (docs/fit.md quotes them)
TRUTH = {"ks": 4.0, "c": 1.6, "b": 2.1}
#: the sensor-noise seed of the logged run
SEED = 2027
#: seconds logged
DURATION = 10.0
#: the log's columns: (its name, the loop's column)
COLUMNS = (("time_s", "t"), ("cmd", "u"), ("pos_m", "x_meas"))
MEASURED = ROOT / "docs" / "measured" / "fit_tutorial.json"
PAGE = ROOT / "docs" / "fit.md"
BEGIN, END = "<!-- fit_tutorial: begin (tools/make_calibration_log.py writes this block) -->", "<!-- fit_tutorial: end -->"
#: the tutorial's command (docs/fit.md), its --out appended
COMMAND = ["fit", "examples/calibration/small_axis.toml", "--data", "examples/calibration/small_axis_log.csv",
           "--columns", "t=time_s,u=cmd,x=pos_m", "--fit-initial"]  # fmt: skip


def tutorial_fit() -> dict:
    """The tutorial's fit, run through the command line from the checkout: its fit.json."""
    with tempfile.TemporaryDirectory(prefix="designer-tutorial-") as tmp:
        here = os.getcwd()
        os.chdir(ROOT)
        try:
            if designer([*COMMAND, "--out", tmp]) != 0:
                raise SystemExit("the tutorial's designer fit failed")
        finally:
            os.chdir(here)
        return json.loads((Path(tmp) / "fit.json").read_text(encoding="utf-8"))


def render(doc: dict) -> str:
    """The generated block of docs/fit.md: the fitted table against the truth."""
    head = (f"`designer {' '.join(COMMAND)} --out calibrated`: {doc['solver']['runs']} model runs in "
            f"{doc['solver']['seconds']:.2f} s; residual rms {doc['residual_rms']:.3g} m (at the spec's values "
            f"{doc['residual_rms_start']:.3g} m; the log's noise is 2.5e-5 m).")
    lines = [head,
             "",
             "| parameter | spec's (assumed) value | fitted | 95 % interval | truth (tools/make_calibration_log.py) |",
             "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for k, e in doc["params"].items():
        ci = e["interval_95"]
        lines.append(f"| {k} | {e['start']:.6g} | {e['value']:.6g} | [{ci[0]:.6g}, {ci[1]:.6g}] | "
                     f"{TRUTH.get(k, '-')} |")  # fmt: skip
    return "\n".join(lines)


def log_text() -> str:
    """The CSV text of the log (deterministic: the same spec, truth and seed give the same bytes)."""
    spec = load_spec(SPEC)
    loop = Loop(spec)
    rows = loop.run(loop.samples(DURATION), cols=[c for _, c in COLUMNS], world=TRUTH, seed=SEED)
    lines = [",".join(name for name, _ in COLUMNS)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tools/make_calibration_log.py")
    ap.add_argument("--check", action="store_true", help="only compare with the committed log")
    args = ap.parse_args(argv)
    text = log_text()
    if args.check:
        same = LOG.is_file() and LOG.read_text(encoding="utf-8") == text
        print(f"{LOG.relative_to(ROOT)}: {'up to date' if same else 'differs'}")
        return 0 if same else 1
    LOG.write_text(text, encoding="utf-8")
    print(f"wrote {LOG.relative_to(ROOT)} ({len(text)} bytes)")
    doc = tutorial_fit()
    MEASURED.parent.mkdir(parents=True, exist_ok=True)
    MEASURED.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    page = PAGE.read_text(encoding="utf-8")
    start, end = page.index(BEGIN) + len(BEGIN), page.index(END)
    PAGE.write_text(page[:start] + "\n" + render(doc) + "\n" + page[end:], encoding="utf-8")
    print(f"wrote {MEASURED.relative_to(ROOT)} and the block of {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
