"""A short human-readable summary of an analysis (``designer analyze`` without ``--json``)."""

from __future__ import annotations

import math

from ..util.numbers import number


def _f(x, unit=""):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "unbounded"  # a margin without a bound inside the search
    return number(x) + unit


def format_summary(res, paths=()) -> str:
    lines = [f"{res['name']}: NTSM+UDE p/q = {res['design']['p']}/{res['design']['q']}, rho = {res['design']['rho']:g}, "
             f"filter order {res['design']['order']}, T = {res['design']['T']:g}, k = {res['design']['k']}, "
             f"Ts = {res['design']['Ts']:g}"]  # fmt: skip
    lines.append(f"  bandwidth of Gf            {_f(res['bandwidth_rad_s'], ' rad/s')}")
    for e in res["estimation_error_gain"]:
        lines.append(f"  estimation error at {_f(e['omega'])} rad/s   |E| = {_f(e['gain'])} (paper), "
                     f"{_f(e['closed_loop_gain'])} (closed loop); steady amplitude {_f(e['closed_loop_error_amplitude'])}")  # fmt: skip
    lines.append(f"  u_n transient peak         {_f(res['un_transient_peak'])} from sigma(0) = {_f(res['sigma0'])}"
                 + (f" (nonlinear loop: {_f(res['un_transient_peak_nominal']['peak'])})" if "un_transient_peak_nominal" in res else ""))  # fmt: skip
    lines.append(f"  w_hat overshoot, step in w {_f(100 * res['step_overshoot'])} % (closed loop {_f(100 * res['step_overshoot_closed_loop'])} %)")
    lines.append(f"  margins (sampled, z^-1)    PM {_f(res['phase_margin_deg'], ' deg')}, GM {_f(res['gain_margin'])} "
                 f"({_f(res['gain_margin_db'], ' dB')}), delay margin {_f(res['delay_margin_s'], ' s')}")  # fmt: skip
    lines.append(f"  Euler bounds               estimator Ts < {_f(res['euler_max_Ts_estimator'])} s, loop Ts < "
                 f"{_f(res['euler_max_Ts_loop'])} s (sampled-data loop {_f(res['sampled_max_Ts_loop'])} s, with delay "
                 f"{_f(res['sampled_max_Ts_loop_delay'])} s)")  # fmt: skip
    lines.append(f"  closed loop stable         {res['closed_loop_stable']} ({res['linearisation']['basis']})")
    for c in res.get("claims", []):
        verdict = "n/a" if c.get("holds_at_design") is None else ("holds" if c["holds_at_design"] else "DOES NOT HOLD")
        lines.append(f"  claim {c['id']:<7}              {verdict}: {c.get('claim', c['message'])}")
    df = res.get("describing_function") or {}
    if df.get("applicable"):
        if not df["cycles"]:
            lines.append("  describing function        no limit cycle predicted")
        for c in df["cycles"]:
            lines.append(f"  describing function        {'stable' if c['stable'] else 'unstable'} cycle: e1 {_f(c['e1_amplitude'])} "
                         f"at {_f(c['frequency_hz'], ' Hz')}")  # fmt: skip
        for cmp in df.get("comparison", []):
            sm = cmp["simulated"]
            tail = (f" (amplitude {cmp['amplitude_error']:+.1%}, frequency {cmp['frequency_error']:+.1%})"
                    if "amplitude_error" in cmp else "")  # fmt: skip
            lines.append(f"    simulated from it        {sm['kind']}: e1 {_f(sm['e1_amplitude'])} at {_f(sm['frequency_hz'], ' Hz')}{tail}")
        for run in df.get("initial_error_runs", []):
            lines.append(f"    from e(0) = ({run['e0'][0]:g}, {run['e0'][1]:g})  {run['kind']}: e1 amplitude "
                         f"{_f(run['e1_amplitude'])} at {_f(run['frequency_hz'], ' Hz')} over the last quarter")  # fmt: skip
    for r in res.get("requirements", []):
        lines.append(f"  requirement {r['name']:<28} {'ok' if r['ok'] else 'VIOLATED'}: {_f(r['value'])} vs {_f(r['limit'])}")
    if paths:
        lines.append(f"  wrote {', '.join(p.name for p in paths)} to {paths[0].parent}")
    return "\n".join(lines)
