"""``designer analyze`` on the examples and on the variants docs/analysis.md quotes.

* ``analysis_paper_sim`` / ``analysis_rig``: ``designer analyze examples/<spec>.toml --json`` (the
  whole document), with the figures the page derives from it (milliseconds, ratios, the
  describing-function errors as percentages);
* ``analysis_limit_cycles``: the describing-function prediction and its simulation
  (``analyze``'s ``describing_function`` entry) on the variants of the paper example the
  limit-cycle table lists;
* ``analysis_rig_differentiator``: the rig's differentiator bound L against its transients
  (the sensing analysis's ``check_transients``), and battery (a) on a copy with a smaller L;
* ``estimators_constant_w`` (docs/laws.md): the paper's estimator and the classical UDE under a
  constant disturbance;
* ``custom_step_cost`` (docs/laws.md): ``benchmarks/step_cost.py`` on the custom restatement of
  NTSM+UDE and on the built-in law.
"""

from __future__ import annotations

from pathlib import Path

import designer
from designer.analysis.core import describing_function, jsonable

ROOT = Path(__file__).resolve().parents[2]
PAPER_SIM = ROOT / "examples" / "paper_sim.toml"
RIG = ROOT / "examples" / "pneumatic_rig.toml"

#: the limit-cycle table's designs: the paper example with p/q = 5/3 and T = 0.01 at these rho, k
CYCLE_DESIGNS = {
    "rho2_k0.5": {"rho": 2.0, "T": 0.01, "k": 0.5},
    "rho50_k0.5": {"rho": 50.0, "T": 0.01, "k": 0.5},
    "rho20_k1": {"rho": 20.0, "T": 0.01, "k": 1.0},
}
#: near p/q = 2: p/q = 37/19 on the paper example's earlier gains (rho = 50, T = 0.01, k = 2)
NEAR_RELAY = {"p": 37, "q": 19, "rho": 50.0, "T": 0.01, "k": 2.0}


def _pct(x):
    return None if x is None else 100.0 * x


def _df_summary(df: dict, keep: bool = True) -> dict:
    """The describing-function entry with its stable prediction, its simulation and the errors
    (of the first stable predicted cycle), and the largest cycle the initial-error runs end on."""
    out = {"describing_function": df} if keep else {}
    stable = [c for c in df.get("cycles", []) if c["stable"]]
    unstable = [c for c in df.get("cycles", []) if not c["stable"]]
    out["n_stable_cycles"] = len(stable)
    out["predicted"] = stable[0] if stable else None
    out["unstable_predicted"] = unstable[0] if unstable else None
    comp = df.get("comparison") or []
    if comp:
        c = comp[0]
        out["simulated"] = c["simulated"]
        out["amplitude_error"] = c.get("amplitude_error")
        out["frequency_error"] = c.get("frequency_error")
    cyc = [r for r in df.get("initial_error_runs", []) if r["kind"] == "limit cycle"]
    out["initial_error_cycle"] = max(cyc, key=lambda r: r["e1_amplitude"]) if cyc else None
    return out


def _analysis(path: Path, **changes) -> dict:
    d = designer.load(path)
    if changes:
        d = d.with_params(**changes)
    return jsonable(d.analyze())


def _derived(a: dict) -> dict:
    """The figures the page states that are not a key of the analysis."""
    m = a["margins_measured"]
    claims = {c["id"]: c for c in a["claims"]}
    f21, f24 = claims["filter"]["filter_21"], claims["filter"]["filter_24"]
    tk = a["tk_map"]
    unstable_k = [p["k"] for p in tk["points"] if not p["stable"]]
    sweep = a["linearisation"].get("frozen_sweep") or []
    return {
        "delay_margin_ms": 1e3 * a["delay_margin_s"],
        "delay_margin_measured_ms": 1e3 * a["delay_margin_measured_s"],
        "delay_margin_measured_samples": round(a["delay_margin_measured_s"] / a["design"]["Ts"]),
        "n_points": len(tk["points"]),
        "n_converging": sum(p.get("verdict") == "converges" for p in tk["points"]),
        "max_unstable_k": max(unstable_k) if unstable_k else None,
        # (24) against (21) at equal linear error: the u_n peaks, and (21)'s over (24)'s minus 1
        "filter_21_over_24": f21["un_peak"] / f24["un_peak"] - 1.0,
        "frozen_sweep_unstable_e2": [s["e2"] for s in sweep if not s["stable"]],
        "frozen_sweep_points": len(sweep),
        "gain_range": m.get("gain_range"),
        "df": (df := _df_summary(a["describing_function"], keep=False)),
        "df_amplitude_error_pct": _pct(df.get("amplitude_error")),
        "df_frequency_error_pct": _pct(df.get("frequency_error")),
        "df_frequency_error_abs_pct": None if df.get("frequency_error") is None else abs(_pct(df["frequency_error"])),
    }


def paper_sim() -> dict:
    """``designer analyze examples/paper_sim.toml --json``, and the figures derived from it."""
    a = _analysis(PAPER_SIM)
    return {"analysis": a, **_derived(a)}


def rig() -> dict:
    """``designer analyze examples/pneumatic_rig.toml --json`` (the measured margins on the rig
    model), and the figures derived from it."""
    a = _analysis(RIG)
    return {"analysis": a, **_derived(a)}


def limit_cycles() -> dict:
    """The describing function (harmonic balance, each predicted stable cycle simulated, the
    [check] initial errors simulated) on the paper example at the limit-cycle table's gains, and
    near p/q = 2."""
    base = designer.load(PAPER_SIM)
    out = {"designs": {}}
    for name, changes in {**CYCLE_DESIGNS, "near_relay": NEAR_RELAY}.items():
        df = describing_function(base.with_params(**changes).model, simulate=True)
        s = _df_summary(df)
        s["params"] = changes
        s["amplitude_error_pct"] = _pct(s.get("amplitude_error"))
        s["frequency_error_pct"] = _pct(s.get("frequency_error"))
        out["designs"][name] = s
    return out


#: the rig example's differentiator bound against the one its scenario alone would ask for
LOW_L = 3.3
#: initial position errors (m) tried on the copy with LOW_L
LOW_L_STARTS = (0.08, 0.04, 0.02)


def rig_differentiator() -> dict:
    """The rig example's differentiator in battery (a): the largest |x''| of its initial-error runs
    (the sensing analysis's ``acceleration.check_transients``), and battery (a) and the u_n
    transient on a copy with ``L = LOW_L`` from each of ``LOW_L_STARTS``."""
    from designer.analysis.requirements import sigma0_for
    from designer.measured import Battery
    from designer.model import law_model
    from designer.studies.sensing import check_transients

    d = designer.load(RIG)
    low = d.with_params(**{"differentiator.L": LOW_L})
    b = Battery(low.spec)
    runs = {f"{e:g}": b.initial_error_job((e, 0.0))().as_dict() for e in LOW_L_STARTS}
    sigma0 = sigma0_for(low.spec, law_model(low.spec))
    return {
        "check_transients": check_transients(d.spec),
        "low_L": {"L": LOW_L, "runs": runs, "sigma0": sigma0, "un_peak": b.un_peak(sigma0)},
    }


#: the constant-disturbance run of the two estimators: the paper example regulating (x_d = 0) under w = 1
CONSTANT_W = {"simulation.disturbance": "1", "simulation.reference": "0", "simulation.duration": 30.0}
#: |w - w_hat| is taken from this time on, s
CONSTANT_W_FROM = 20.0


def estimators_constant_w() -> dict:
    """``designer simulate`` of the paper example with a constant w (``CONSTANT_W``), the paper's
    estimator and the classical UDE: max |w - w_hat| from ``CONSTANT_W_FROM`` s on, and each law's metrics."""
    import numpy as np

    res = designer.load(PAPER_SIM).with_params(**CONSTANT_W).simulate(["ntsm_ude_classical"])
    out = {"scenario": CONSTANT_W, "from_s": CONSTANT_W_FROM, "laws": {}}
    for key in res:
        run = res[key]
        late = run.t >= CONSTANT_W_FROM
        out["laws"][key] = {"max_abs_w_error_late": float(np.max(np.abs(run.w[late] - run.w_hat[late]))),
                            "metrics": res.metrics[key]}  # fmt: skip
    return out


CUSTOM = ROOT / "examples" / "custom_ntsm_ude.toml"
BENCH_STEP_COST = ROOT / "benchmarks" / "step_cost.py"


def _designer_instr(spec: Path) -> dict:
    import re
    import subprocess
    import sys

    res = subprocess.run([sys.executable, str(BENCH_STEP_COST), str(spec)], capture_output=True, text=True, check=True,
                         cwd=ROOT, timeout=600)  # fmt: skip
    m = re.search(r"^\s*designer\s+([\d.]+)\s+([\d.]+)\s+(\S+)\s*$", res.stdout, re.MULTILINE)
    if m is None:
        raise ValueError(f"benchmarks/step_cost.py printed no designer row:\n{res.stdout}")
    return {"output": res.stdout, "instr_per_step": float(m[1]), "ns_per_step": float(m[2])}


def custom_step_cost() -> dict:
    """``benchmarks/step_cost.py`` on the custom restatement of NTSM+UDE (examples/custom_ntsm_ude.toml)
    and on the built-in law it restates (examples/paper_sim.toml): designer's instructions per step."""
    custom, builtin = _designer_instr(CUSTOM), _designer_instr(PAPER_SIM)
    return {"custom": custom, "builtin": builtin,
            "custom_minus_builtin": custom["instr_per_step"] - builtin["instr_per_step"]}  # fmt: skip


MEASUREMENTS = {
    "custom_step_cost": custom_step_cost,
    "analysis_paper_sim": paper_sim,
    "analysis_rig": rig,
    "analysis_limit_cycles": limit_cycles,
    "analysis_rig_differentiator": rig_differentiator,
    "estimators_constant_w": estimators_constant_w,
}
