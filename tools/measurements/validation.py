"""docs/validation.md's figures: the tools' versions, `designer verify` of the three examples on the
host and the emulated targets, the soak, the instructions per sample and the tool's own time."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks"
GENERATED = ROOT / "generated"
EXAMPLES = ("paper_sim", "pendulum", "pneumatic_rig")
TARGETS = ("host", "ppc", "armhf")
#: the soak's length and statistics window in samples: the paper example at benchmarks/soak.py's
#: default (10^8 samples, windows of 10^6); the rig, whose plant model costs about ten times as
#: much per sample, at a tenth of that (10^7 samples, windows of 10^5: still 100 windows)
SOAK_PAPER = (100_000_000, 1_000_000)
SOAK_RIG = (10_000_000, 100_000)
#: tool_time.py's repeats (its default is 7; each is a fresh import, check, generate and run: about a minute here)
TOOL_TIME_REPEAT = 1


def _env():
    """The environment with this interpreter's scripts (the `designer` command) on PATH."""
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def _run(cmd, timeout=600) -> str:
    res = subprocess.run(
        [str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=_env(), check=False
    )
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {res.returncode}: {res.stderr.strip()[-600:]}")
    return res.stdout


def _version(cmd, pattern=r"(\d+\.\d+)") -> str | None:
    if shutil.which(cmd[0]) is None:
        return None
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    m = re.search(pattern, res.stdout + res.stderr)
    return m[1] if m else None


def tools() -> dict:
    """The versions of the tools the validation runs (major.minor), and the machine's cores."""
    return {
        "cores": os.cpu_count(),
        "gcc": _version(["gcc", "-dumpfullversion"]),
        "clang": _version(["clang", "--version"], r"clang version (\d+)"),
        "cppcheck": _version(["cppcheck", "--version"]),
        "frama_c": _version(["frama-c", "-version"], r"(\d+)\."),
        "qemu_ppc": _version(["qemu-ppc", "--version"]),
        "valgrind": _version(["valgrind", "--version"]),
    }


def _summary(doc: dict) -> dict:
    outs = doc["outputs"].values()
    return {
        "samples": doc["samples"],
        "ok": doc["ok"],
        "c_vs_python_max_rel": max(o["c_vs_python_max_rel"] for o in outs),
        "c_vs_python_max_rel_magnitude": max(o.get("c_vs_python_max_rel_magnitude", 0.0) for o in outs),
        "c_vs_model_max_rel": max(o["c_vs_model_max_rel_normwise"] for o in outs),
        "model_samples_at_a_decision_boundary": doc["model_samples_at_a_decision_boundary"],
    }


def verify() -> dict:
    """``designer verify generated/EXAMPLE --target T --json`` for the three examples on the host,
    ppc and armhf (the cross compilers and qemu-user must be installed): each report whole, and
    per example and target the largest difference over outputs and next states."""
    reports, summary = {}, {}
    for ex in EXAMPLES:
        reports[ex], summary[ex] = {}, {}
        for t in TARGETS:
            doc = json.loads(
                _run([sys.executable, "-m", "designer", "verify", GENERATED / ex, "--target", t, "--json"])
            )
            reports[ex][t], summary[ex][t] = doc, _summary(doc)
        summary[ex]["c_vs_model_max_rel"] = max(summary[ex][t]["c_vs_model_max_rel"] for t in TARGETS)
    return {
        "summary": summary,
        "c_vs_model_max_rel": max(s["c_vs_model_max_rel"] for s in summary.values()),
        "c_vs_python_host_max_rel": max(s["host"]["c_vs_python_max_rel"] for s in summary.values()),
        "bound_rel": reports["paper_sim"]["host"]["bound_rel"],
        "reports": reports,
    }


def _soak(spec: str, steps: int, window: int) -> dict:
    cmd = [sys.executable, BENCH / "soak.py", ROOT / "examples" / spec, "--steps", steps, "--window", window, "--json"]
    return json.loads(_run(cmd))


def soak_paper() -> dict:
    """``benchmarks/soak.py examples/paper_sim.toml --json``: 10^8 samples of the C closed loop."""
    return _soak("paper_sim.toml", *SOAK_PAPER)


def soak_rig() -> dict:
    """``benchmarks/soak.py examples/pneumatic_rig.toml --steps 1e7 --window 1e5 --json``."""
    return _soak("pneumatic_rig.toml", *SOAK_RIG)


ROW = re.compile(
    r"^(?P<name>designer|casadi\+cse|casadi|sympy\+cse|sympy)\s+(?P<ir>[\d.]+)\s+(?P<ns>[\d.]+)\s+(?P<rel>\S+)$"
)


def step_cost() -> dict:
    """``benchmarks/step_cost.py`` (the paper example, its default 200 000 steps): its printed
    table, stack and sizes parsed, and the ratio and the PowerPC estimate computed here."""
    text = _run([sys.executable, BENCH / "step_cost.py"])
    variants, stack, sizes = {}, {}, {}
    for line in text.splitlines():
        line = line.strip()
        if m := ROW.match(line):
            variants[m["name"]] = {
                "instr_per_step": float(m["ir"]),
                "ns_per_step": float(m["ns"]),
                "max_rel_vs_reference": float(m["rel"]),
            }
        elif line.startswith("stack:"):
            fn, size, *_ = line.split(":", 1)[1].split()
            stack[fn] = int(size)
        elif line.startswith("sizes:"):
            sizes = {k: int(v) for k, v in re.findall(r"(\w+) (\d+) B", line)}
    sys.path.insert(0, str(BENCH))
    try:
        import step_cost as bench  # the benchmark's constants
    finally:
        sys.path.remove(str(BENCH))
    ours = variants["designer"]["instr_per_step"]
    best_casadi = min(variants["casadi"]["instr_per_step"], variants["casadi+cse"]["instr_per_step"])
    t_us = round(ours) * bench.CPI_603E / bench.CLOCK_603E * 1e6
    sample_us = 100.0  # the rig's Ts = 1e-4 s
    other_stack = sorted(set(stack.values()))
    return {
        "output": text,
        "variants": variants,
        "stack": stack,
        "stack_sizes": other_stack,
        "sizes": sizes,
        "ours_over_casadi": ours / best_casadi,
        "instr_rounded": round(ours),
        "cpi_603e": bench.CPI_603E,
        "clock_603e_mhz": bench.CLOCK_603E / 1e6,
        "ppc_us_per_sample": t_us,
        "ppc_fraction_of_sample": t_us / sample_us,
    }


def tool_time() -> dict:
    """``benchmarks/tool_time.py --repeat 1`` (fresh processes, interleaved): the best times and
    the ratios it prints."""
    text = _run([sys.executable, BENCH / "tool_time.py", "--repeat", TOOL_TIME_REPEAT])
    best = {m[1]: float(m[2]) for m in re.finditer(r"^(\w+)\s+best\s+([\d.]+) s", text, re.MULTILINE)}
    m = re.search(r"^check/import: ([\d.]+) run/import: (\S+)", text, re.MULTILINE)
    return {"output": text, "repeat": TOOL_TIME_REPEAT, "best_seconds": best, "check_over_import": float(m[1]),
            "run_seconds": best.get("run")}  # fmt: skip


MEASUREMENTS = {
    "validation_tools": tools,
    "validation_verify": verify,
    "validation_soak_paper": soak_paper,
    "validation_soak_rig": soak_rig,
    "validation_step_cost": step_cost,
    "validation_tool_time": tool_time,
}
