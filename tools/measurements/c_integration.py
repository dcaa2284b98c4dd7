"""docs/c-integration.md's figures: anti-windup under a long saturation (the experiment of
tests/test_faults.py), and a float32 build of the paper example against its derived bound."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

from designer.build import build
from designer.laws import LAWS
from designer.spec import parse_spec
from designer.util.files import write_files
from designer.verification.host import load_reference

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

#: the experiment of tests/test_faults.py::_overshoot: x from rest to x_d = 1 with |u| <= U_MAX
U_MAX, SECONDS, TS, TARGET = 0.5, 15.0, 1e-4, 1.0


def _toml(doc: dict, prefix="") -> str:
    lines, tables = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, bool):
            lines.append(f"{k} = {'true' if v else 'false'}")
        elif isinstance(v, str):
            lines.append(f"{k} = {json.dumps(v)}")
        else:
            lines.append(f"{k} = {v!r}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        out += f"\n[{prefix}{k}]\n" + _toml(v, prefix=f"{prefix}{k}.")
    return out


def _overshoot(law, gains, aw, work: Path, ude=True) -> dict:
    """tests/test_faults.py's loop: the nominal plant x'' = u (f = 0, g = 1) under the generated
    Python reference (bit-identical to the C), x from rest towards x_d = 1, |u| <= 0.5."""
    doc = {"name": "aw", "sample_time": TS, "plant": {"f": "0", "g": "1", "params": {}},
           "controller": {"law": law, **gains}, "check": {"duration": 5.0},
           "actuator": {"u_min": -U_MAX, "u_max": U_MAX, "anti_windup": aw}}  # fmt: skip
    spec = parse_spec(_toml(doc).encode())
    ref = load_reference(write_files(build(spec, run_check=False).files, work / f"{law}{aw}{ude}"))
    ctl = ref.Controller()
    x = y = 0.0
    peak, saturated = -math.inf, 0
    for _ in range(int(SECONDS / TS)):
        o = ctl.step(x, y, TARGET, 0.0, 0.0, ude_enable=ude)
        x, y = x + TS * y, y + TS * o.u
        peak = max(peak, x)
        saturated += abs(o.u) >= U_MAX
    return {"overshoot": peak - TARGET, "saturated_seconds": saturated * TS}


def anti_windup() -> dict:
    """The overshoot of NTSM+UDE and PID (their default gains) with and without anti-windup, and of
    the same loops without integral action (the estimator off; PID with ki = 1e-9)."""
    ntsm, pid = LAWS["ntsm_ude"].defaults, LAWS["pid"].defaults
    with tempfile.TemporaryDirectory(prefix="designer-aw-") as tmp:
        work = Path(tmp)
        return {
            "u_max": U_MAX,
            "seconds": SECONDS,
            "ntsm_ude": {"anti_windup": _overshoot("ntsm_ude", ntsm, True, work),
                         "without": _overshoot("ntsm_ude", ntsm, False, work),
                         "no_estimator": _overshoot("ntsm_ude", ntsm, True, work, ude=False)},
            "pid": {"anti_windup": _overshoot("pid", pid, True, work),
                    "without": _overshoot("pid", pid, False, work),
                    "pd_only": _overshoot("pid", dict(pid, ki=1e-9), True, work)},
        }  # fmt: skip


def float32_bound() -> dict:
    """``designer verify --json`` of the paper example built with ``precision = "float32"`` (as
    tests/test_float32.py builds it): the float C against its derived bound, and by how much u
    differs from the double reference."""
    text = (EXAMPLES / "paper_sim.toml").read_text()
    text = text.replace('name = "paper_sim"', 'name = "paper_sim_f32"\nprecision = "float32"', 1)
    with tempfile.TemporaryDirectory(prefix="designer-f32-") as tmp:
        spec_path = Path(tmp) / "paper_sim_f32.toml"
        spec_path.write_text(text)
        out = Path(tmp) / "out"
        for cmd in (["generate", spec_path, "--out", out], ["verify", out, "--json"]):
            res = subprocess.run(
                [sys.executable, "-m", "designer", *map(str, cmd)],
                capture_output=True,
                text=True,
                timeout=600,
                check=False,
            )
            if res.returncode != 0:
                raise RuntimeError(f"designer {cmd[0]} exited {res.returncode}: {res.stderr[-600:]}")
        doc = json.loads(res.stdout)
    bound = doc["float32_bound"]
    worst = max(bound, key=lambda o: bound[o]["max_ratio"])
    real = max((o for o in bound if o != "fault"), key=lambda o: bound[o]["max_ratio"])
    return {
        "report": doc,
        "samples": doc["samples"],
        "max_ratio": bound[worst]["max_ratio"],
        "max_ratio_output": worst,
        "max_ratio_real": bound[real]["max_ratio"],
        "max_ratio_real_output": real,
        "u_max_abs_difference": bound["u"]["max_abs_difference"],
        "u_max_bound": bound["u"]["max_bound"],
    }


MEASUREMENTS = {"c_integration_anti_windup": anti_windup, "c_integration_float32": float32_bound}
