"""Benchmarks that cannot rot (issue 26): every script in benchmarks/ runs in its quick mode.

Each script has ``--quick`` (a script without it fails here: argparse exits 2), runs to the end
and prints its figure -- the line the issue's goals are stated in, matched below for the scripts
that have one.  The figures themselves are not judged (the machine is shared); the scripts'
own assertions are (sim_speed's bit-for-bit agreement of python-control and the engine,
sweep_scale's identical results, step_cost's agreement with the reference).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, need_tool

BENCHMARKS = sorted((ROOT / "benchmarks").glob("*.py"))
#: script -> lines its quick run must print (regular expressions, each matching a whole line)
FIGURES = {
    "battery_cost.py": [r"battery: [0-9.]+ s warm, [0-9.]+ s cold"],
    "sim_speed.py": [r"agreement over \d+ steps: max \|dx\| = 0, max \|dy\| = 0", r"ratio: \d+"],
    "soak.py": [r"soak \w+: .* samples/s\)"],
    "step_cost.py": [r"ours/casadi: [0-9.]+"],
    "sweep_scale.py": [r"identical results \(batched vs single\): True", r"batched/single: [0-9.]+",
                       r"identical results across the three backends: True", r"scaling: [0-9.]+"],
    "tool_time.py": [r"generate-after-check: [0-9.]+ s", r"check/import: [0-9.]+ run/import: n/a"],
}  # fmt: skip
#: the tools a script needs beyond Python
TOOLS = {"step_cost.py": ("gcc", "valgrind"), "soak.py": ("gcc",)}


def test_every_script_is_listed():
    """A new benchmark is run below like the others; the figures table names only real scripts."""
    assert BENCHMARKS and set(FIGURES) <= {p.name for p in BENCHMARKS}


@pytest.mark.slow
@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.name)
def test_quick_mode_runs_and_prints_its_figure(script):
    for tool in TOOLS.get(script.name, ()):
        need_tool(tool)
    env = dict(os.environ)  # the test run's cache (conftest), and the venv's designer command on PATH
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    res = subprocess.run([sys.executable, str(script), "--quick"], check=False, capture_output=True, text=True, cwd=ROOT, env=env,
                         timeout=900)  # fmt: skip
    assert res.returncode == 0, f"{script.name} --quick exited {res.returncode}:\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"
    lines = res.stdout.splitlines()
    for figure in FIGURES.get(script.name, ()):
        assert any(re.fullmatch(figure, ln.strip()) for ln in lines), f"{script.name}: no line {figure!r} in\n{res.stdout}"
