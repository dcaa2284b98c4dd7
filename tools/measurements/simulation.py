"""docs/simulation.md: the loop's speed, the plant solvers measured, the rig model's tables."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from docs_numbers import formatted  # the pages' one number rule (tools/ is on the path of both runners)

ROOT = Path(__file__).resolve().parents[2]


def _benchmark(script: str, *args) -> str:
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], capture_output=True, text=True,
                         timeout=1800, check=True)  # fmt: skip
    return res.stdout


def _float(pattern: str, text: str) -> float:
    return float(re.search(pattern, text)[1])


def sim_speed() -> dict:
    """``python benchmarks/sim_speed.py``: python-control against the engine on the same RK4 loop."""
    out = _benchmark("sim_speed.py")
    return {
        "output": out.splitlines(),
        "agreement_steps": int(_float(r"agreement over (\d+) steps", out)),
        "python_control_steps_per_s": _float(r"python-control .* = ([0-9.e+]+) steps/s", out),
        "engine_comparison_s": _float(r"steps in ([0-9.]+) s = [0-9.e+]+ steps/s \(best", out),
        "engine_steps_per_s": _float(r"steps in [0-9.]+ s = ([0-9.e+]+) steps/s \(best", out),
        "ratio": _float(r"ratio: (\d+)", out),
        "comparison_loops": int(_float(r"\((\d+) loops x", out)),
        "comparison_steps_per_loop": int(_float(r"loops x (\d+) steps", out)),
    }


def _parameter_table() -> str:
    """The rig model's parameters as designer/plants/pneumatic.py defines them (its PARAMETERS)."""
    from designer.plants.pneumatic import PARAMETERS, TERMS

    term = {key: name for name, overrides in TERMS.items() for key in overrides}
    rows = ["| key | default | unit | source |", "|---|---|---|---|"]
    rows += [f"| `{key}` | {value:g} | {unit} | {source}{f' (term `{term[key]}`)' if key in term else ''} |"
             for key, (value, unit, source) in PARAMETERS.items()]  # fmt: skip
    return "\n".join(rows)


RIG = ROOT / "examples" / "pneumatic_rig.toml"
#: the plant solvers the page compares on the rig: (plant_solver, plant_substeps)
SOLVERS = (("euler", 1), ("rk4", 1), ("rk4", 2), ("rk4", 4), ("rk4", 16))


def _with_solver(text: str, solver: str, substeps: int) -> str:
    return text.replace("[simulation]\n", f'[simulation]\nplant_solver = "{solver}"\nplant_substeps = {substeps}\n', 1)


def rig_solvers() -> dict:
    """The rig example's scenario with each plant solver of :data:`SOLVERS`: ``designer simulate``'s
    ``discretisation`` (the replay at twice the substeps, the closed loop rerun at twice the
    substeps and with the next noise seed) and the wall time of the simulation."""
    import time

    import designer

    text = RIG.read_text(encoding="utf-8")
    out = {}
    for solver, substeps in SOLVERS:
        t0 = time.perf_counter()
        metrics = designer.load(_with_solver(text, solver, substeps)).simulate(reference=True).metrics["ntsm_ude"]
        out[f"{solver}_{substeps}"] = {**metrics["discretisation"], "wall_s": time.perf_counter() - t0,
                                       "samples": metrics["samples"]}  # fmt: skip
    return out


def rig_experiment() -> dict:
    """``designer simulate examples/pneumatic_rig.toml --decompose``: the experiment of Figures 12-17
    (the estimator off at 30 s) with its switch-off decomposition; ``metrics.json``'s document."""
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "designer", "simulate", str(RIG), "--decompose", "--out", tmp],
                       capture_output=True, text=True, timeout=1800, check=True)  # fmt: skip
        doc = json.loads(Path(tmp, "metrics.json").read_text(encoding="utf-8"))
    doc["derived"] = _switch_off_figures(doc["switch_off_decomposition"])
    return doc


def _switch_off_figures(s: dict) -> dict:
    """The figures the page draws from the decomposition: how far the sinusoid is from the paper's,
    the smallest sinusoid with one term off, how many "alone" runs diverge."""
    fit, dec = s["fit"], s["decomposition"]
    target = fit["predicted"]["target_amplitude"]
    off = [t["off"] for t in dec["terms"] if t.get("off")]
    alone = [t["alone"] for t in dec["terms"] if t.get("alone")]
    return {
        "sinusoid_over_target": fit["e1_without_estimator"]["amplitude"] / target,
        "smallest_amplitude_one_term_off": min(r["amplitude"] for r in off if r.get("amplitude") is not None),
        "full_dc": dec["full"]["dc"],
        "alone_runs": len(alone),
        "alone_diverged": sum(r.get("diverged_at") is not None for r in alone),
        "search_smallest_over_target": s["search"]["smallest_amplitude_tracking"] / target,
    }


PAPER_SIM = ROOT / "examples" / "paper_sim.toml"
#: the sweeps the page reports: (name, spec, draws, compare)
SWEEPS = (("paper_sim", PAPER_SIM, 500, None), ("pneumatic_rig", RIG, 100, None), ("paper_sim_all", PAPER_SIM, 500, "all"))


def _summary(doc: dict, wall: float) -> dict:
    keep = ("stable_fraction", "bounded_fraction", "l2", "max_abs_u", "tv_u_per_s", "settling_time", "worst")
    laws = {law: {k: v for k, v in s.items() if k in keep} for law, s in doc["laws"].items()}
    return {"samples": doc["samples"], "seed": doc["seed"], "laws": laws, "engine": doc.get("engine"), "wall_s": wall}


def sweeps() -> dict:
    """``designer sweep SPEC --samples N`` (2 local Dask workers) of each of :data:`SWEEPS`: the
    summary per law, the engine's throughput figures and the wall time."""
    import time

    import designer

    out = {}
    for name, spec, draws, compare in SWEEPS:
        t0 = time.perf_counter()
        doc = designer.load(spec).sweep(draws, compare=compare, workers=2)
        out[name] = _summary(doc, time.perf_counter() - t0)
    return out


def sweep_scale() -> dict:
    """``python benchmarks/sweep_scale.py``: the three sweep backends, the batched engine, the projection."""
    out = _benchmark("sweep_scale.py")
    rate = r"([0-9.e+]+) steps/s;"
    return {
        "output": out.splitlines(),
        "in_process_steps_per_s": _float(r"in-process .*? = " + rate, out),
        "dask_1_steps_per_s": _float(r"dask, 1 worker .*? = " + rate, out),
        "dask_2_steps_per_s": _float(r"dask, 2 workers .*? = " + rate, out),
        "ms_per_run_per_worker": _float(r"dask, 1 worker .*?; ([0-9.]+) ms per run per worker", out),
        "projection_efficiency_percent": _float(r"projection: .* and (\d+) % efficiency", out),
        "projection_hours_64": _float(r"efficiency: ([0-9.]+) h", out),
        "projection_hours_1": _float(r"\(([0-9.]+) h on one core\)", out),
        "identical": "identical results across the three backends: True" in out,
        "scaling": _float(r"scaling: ([0-9.]+)", out),
        "batched_over_single": _float(r"batched/single: ([0-9.]+)", out),
        "samples": int(_float(r"in-process\s+(\d+) runs", out)),
    }


#: the sweep sizes of the memory measurement (runs of a 0.01 s scenario, in-process)
MEMORY_RUNS = (2000, 40000)
_MEMORY_PROBE = """
import re, resource, sys
import designer
text = open(sys.argv[1], encoding="utf-8").read()
text = re.sub(r"(?m)^duration = .*$", "duration = 0.01", text)
designer.load(text).sweep(int(sys.argv[2]), workers=1)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def sweep_memory() -> dict:
    """Peak RSS of an in-process sweep of the paper example cut to 0.01 s, at each of
    :data:`MEMORY_RUNS` runs: what one kept row costs."""
    peak = {}
    for runs in MEMORY_RUNS:
        res = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(PAPER_SIM), str(runs)], capture_output=True,
                             text=True, timeout=1800, check=True)  # fmt: skip
        peak[runs] = int(res.stdout.split()[-1]) * 1024  # ru_maxrss is in KiB on Linux
    (n0, n1) = MEMORY_RUNS
    per_row = (peak[n1] - peak[n0]) / (n1 - n0)
    return {"runs": list(MEMORY_RUNS), "peak_rss_mib": [peak[n] / 2**20 for n in MEMORY_RUNS], "bytes_per_row": per_row,
            "kb_per_row": per_row / 1e3, "gb_at_1e6_runs": per_row * 1e6 / 1e9}  # fmt: skip


def rig_fast_modes() -> dict:
    """The rig model's fast modes with a closed form at its defaults (``fast_modes``), and |λ| h at
    the default plant step h = Ts / 2 of the rig example."""
    import designer
    from designer.plants.pneumatic import PARAMETERS, fast_modes

    spec = designer.load(RIG).spec
    h = spec.sample_time / spec.simulation.plant_substeps
    modes = fast_modes({k: v for k, (v, _, _) in PARAMETERS.items()})
    by_what = {}
    for key, lam, what in modes:
        entry = by_what.setdefault(what, {"key": key, "abs_lambda": 0.0})
        entry["abs_lambda"] = max(entry["abs_lambda"], abs(lam))
        entry["abs_lambda_h"] = entry["abs_lambda"] * h
    return {"h": h, "modes": by_what}


def _pct(x) -> str:
    return "-" if x is None else ("0" if x == 0 else f"{formatted(x, '%.2g')} %")


def _solver_table(doc: dict) -> str:
    """rig_solvers.json as the page's table: one column per plant solver, the default in bold."""
    cols = [f"{s}_{n}" for s, n in SOLVERS]
    head = [("**" if c == "rk4_2" else "") + f"{'Euler' if s == 'euler' else 'RK4'} × {n}" + (" (default)**" if c == "rk4_2" else "")
            for c, (s, n) in zip(cols, SOLVERS)]  # fmt: skip
    w = "_with_estimator"
    rows = [
        ("replay at 2N: change of the headline e1 RMS", lambda d: _pct(d[f"e1_rms{w}_change_halving_replay"])),
        ("replay at 2N: max \\|Δx\\| over the run", lambda d: f"{formatted(d['max_abs_x_change_halving_replay'], '.2e' if d['max_abs_x_change_halving_replay'] else '.2g')} m"),
        ("closed loop: headline e1 RMS", lambda d: f"{formatted(d[f'e1_rms{w}'], '.4e')} m"),
        ("closed loop rerun at 2N: change of that e1 RMS", lambda d: _pct(d[f"e1_rms{w}_change_halving_closed_loop"])),
        ("closed loop, the next noise seed: change of that e1 RMS", lambda d: _pct(d[f"e1_rms{w}_change_other_seed"])),
        ("wall time of `designer simulate` with the reference", lambda d: f"{d['wall_s']:.0f} s"),
    ]
    lines = ["| | " + " | ".join(head) + " |", "|---" * (len(cols) + 1) + "|"]
    lines += ["| " + label + " | " + " | ".join(f(doc[c]) for c in cols) + " |" for label, f in rows]
    return "\n".join(lines)


#: blocks of the page (tools/docs_numbers.py)
def _switch_off_text(doc: dict) -> str:
    from designer.studies.switch_off import format_switch_off

    return "```text\n" + format_switch_off(doc["switch_off_decomposition"]).rstrip() + "\n```"


RENDER = {"rig_parameters": (None, _parameter_table), "rig_solvers": _solver_table,
          "rig_switch_off": ("rig_experiment", _switch_off_text)}
MEASUREMENTS = {"sim_speed": sim_speed, "rig_solvers": rig_solvers, "rig_experiment": rig_experiment, "sweeps": sweeps, "sweep_scale": sweep_scale, "sweep_memory": sweep_memory, "rig_fast_modes": rig_fast_modes}
