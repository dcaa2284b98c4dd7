"""The sensing analysis docs/sensing.md documents, on the rig (examples/pneumatic_rig.toml).

``sensing_rig``: ``designer run``'s sensing analysis (``sensing_analysis``, the document written as
``sensing.json``), and beside it what the page checks it against:

* ``derived``: the page's figures computed from that document (ratios, ranges, ms);
* ``fit_at_recommended``: Levant's constants fitted on the open-loop runs at the recommended L
  instead of the spec's (the same fit, ``_levant_recommended``, on the other row);
* ``in_loop``: check ``dif``'s closed-loop runs (the scenario on the nominal plant, with and
  without the noise) at the spec's L and at the recommended L;
* ``check_starts``: check l.sim's battery (a) -- each ``[check]`` initial error, the nominal plant --
  at the spec's L and at the recommended L, with the time of the controller's first fault;
* ``seeds``: the trade-off's closed-loop run (the spec's world, its window) at the spec's L and at
  the recommended L for the noise seeds ``SEEDS``;
* ``input_gain``: battery (a) (check l.sim's runs: every ``[check]`` start, the nominal plant) at
  each trade-off point, with the plant's input gain times each of ``GAINS`` (check (m)'s default
  points and 1).

The page's two tables are generated blocks rendered from it (``RENDER``).
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise
from pathlib import Path

from docs_numbers import formatted  # the pages' one number rule (tools/ is on the path of both runners)

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "examples" / "pneumatic_rig.toml"
#: the noise seeds of the seed comparison (the scenario's is 1)
SEEDS = (1, 2, 3, 4)
#: the input-gain factors of the gain runs: check (m)'s default points and the nominal gain (check l.sim's runs)
GAINS = (0.5, 1.0, 2.0)


def _json(doc):
    """A document as sensing.json holds it (``sensing_section``'s conversion)."""
    from designer.studies.sensing import _finite, _jsonable

    return json.loads(json.dumps(_finite(doc), default=_jsonable))


def _spread(values) -> dict:
    lo, hi = min(values), max(values)
    return {"min": lo, "max": hi, "half_range_over_mid": (hi - lo) / (hi + lo)}


def _derived(doc: dict, ts: float, lam0: float) -> dict:
    lev, hg = doc["tradeoff"]["levant"], doc["tradeoff"]["high_gain"]
    rec, spec_L = doc["recommended"], doc["spec_parameter"]["L"]
    at = {r["L"]: r for r in lev}
    own, best = at[spec_L], at[rec["levant"]["L"]]
    rows = {r["what"] + ":" + r["kind"]: r["conditions"] for r in doc["open_loop"]["rows"]}
    eps_rec = rec["high_gain"]["eps"]
    hg_at = {r["eps"]: r for r in hg}
    i = sorted(hg_at).index(eps_rec)
    above = sorted(hg_at)[i + 1] if i + 1 < len(hg_at) else None
    everything = lev + hg
    return {
        "lambda0_L_Ts": {"recommended": lam0 * rec["levant"]["L"] * ts, "spec": lam0 * spec_L * ts},
        "clean_error_m_s": {
            key: rows[what + ":levant"]["clean"]["relative_rms"] * doc["open_loop"]["reference_velocity_rms"]
            for key, what in (("spec", "the spec's"), ("recommended", "recommended"))
        },
        "constants_1_over_measured": rec["levant"]["predicted_relative_rms"]
        / rows["recommended:levant"]["both"]["relative_rms"],
        "tradeoff_acceleration": _spread([r["max_abs_acceleration"] for r in everything]),
        "max_abs_e1": _spread([r["max_abs_e1"] for r in everything]),
        "levant_e1_rms": _spread([r["e1_rms"] for r in lev]),
        "high_gain_e1_rms": _spread([r["e1_rms"] for r in hg]),
        "levant_tv_per_L": _spread([r["tv_u_per_s"] / r["L"] for r in lev]),
        "levant_tv_per_L_from_recommended": _spread(
            [r["tv_u_per_s"] / r["L"] for r in lev if r["L"] >= rec["levant"]["L"]]
        ),
        "levant_tv_below_recommended": _spread([r["tv_u_per_s"] for r in lev if r["L"] < rec["levant"]["L"]]),
        "high_gain_slopes": _spread(
            [c["slope"] for r in doc["open_loop"]["rows"] if r["kind"] == "high_gain" for c in r["conditions"].values()]
        ),
        "high_gain_below_levant_min_ms": [1e3 * r["eps"] for r in hg if r["e1_rms"] < min(x["e1_rms"] for x in lev)],
        "high_gain_tv_ratio_per_doubling": _spread([a["tv_u_per_s"] / b["tv_u_per_s"] for a, b in pairwise(hg)]),
        "tv_spec_over_recommended": own["tv_u_per_s"] / best["tv_u_per_s"],
        "eps_rec_tv_over_double": hg_at[eps_rec]["tv_u_per_s"] / hg_at[above]["tv_u_per_s"] if above else None,
        "eps_double_ms": 1e3 * above if above else None,
        "eps_ms": [1e3 * r["eps"] for r in hg],
        "eps_rec_ms": 1e3 * eps_rec,
        "eps_min_euler_ms": 1e3 * rec["high_gain"]["eps_min_euler"],
        "best_eps_ms": {k: 1e3 * v["eps"] for k, v in doc["best_measured"].get("high_gain", {}).items()},
        "all_tracking": all(r["tracking"] for r in everything),
        # the closed-loop runs the page names, by what they are (not by their place in the list)
        "closed": {
            "spec": own,
            "recommended": best,
            "smallest_L": lev[0],
            "largest_L": lev[-1],
            "high_gain_recommended": hg_at[eps_rec],
            "high_gain_smallest": hg[0],
            "high_gain_largest": hg[-1],
        },
        "eps_smallest_ms": 1e3 * hg[0]["eps"],
        "eps_largest_ms": 1e3 * hg[-1]["eps"],
    }


def _holding(rows: list[dict], key: str, gain: float | None = None) -> dict:
    """Over the trade-off's points (ascending): the smallest value from which every larger one holds
    every [check] start (at ``gain``, or at every gain of ``GAINS``), and the largest up to which
    every smaller one does (None: no such point)."""
    ok = [all(p["holds"] for p in r["points"] if gain is None or p["gain"] == gain) for r in rows]
    values = [r[key] for r in rows]
    from_ = next((values[i] for i in range(len(rows)) if all(ok[i:])), None)
    upto = next((values[i] for i in reversed(range(len(rows))) if all(ok[: i + 1])), None)
    return {"from": from_, "up_to": upto, "failing": [v for v, o in zip(values, ok) if not o]}


def _first_fault(loop, n, world) -> dict:
    import numpy as np

    from designer.engine import PLANT_ERROR

    log = loop.run(n, cols=("t", PLANT_ERROR, "fault"), world=world)
    faulted = np.nonzero(log[:, 2])[0]
    return {"first_fault_s": float(log[faulted[0], 0]) if faulted.size else None,
            "samples_run": len(log), "samples": int(n)}  # fmt: skip


def _starts(battery, pool) -> list[dict]:
    """Battery (a) from each [check] initial error: the run's verdict, and its first fault."""
    jobs = [pool.submit(j) for j in battery.initial_error_jobs()]
    n = battery.samples(battery.spec.check.duration, "(a)")
    faults = [pool.submit(_first_fault, battery.loop, n, battery.initial_error_world(e0))
              for e0 in battery.spec.check.initial_errors]  # fmt: skip
    out = []
    for e0, j, f in zip(battery.spec.check.initial_errors, jobs, faults):
        run = j.result()
        out.append({"initial_error": list(e0), **run.as_dict(), "verdict": battery.verdict(run), **f.result()})
    return out


def _gain_points(battery, params, pool) -> list[dict]:
    """Battery (a) at the input-gain factors ``GAINS`` (check (m)'s default points), with ``params``:
    whether every [check] start holds, and the largest steady |e1| (None when a run fails)."""
    out = []
    for c in GAINS:
        runs = [
            f.result()
            for f in [pool.submit(j) for j in battery.initial_error_jobs(params=params, world={"input_gain": c})]
        ]
        amps = [r.amplitude for r in runs]
        out.append({"gain": c, "holds": battery.holds(runs), "kinds": [r.kind for r in runs],
                    "max_amplitude": None if any(a is None or not math.isfinite(a) for a in amps) else max(amps)})  # fmt: skip
    return out


def _seed_runs(loop, n, t0, params, pool) -> dict:
    import numpy as np

    from designer.engine import PLANT_ERROR

    def e1_rms(seed):
        log = loop.run(n, cols=("t", PLANT_ERROR), params=params, seed=seed)
        e1 = log[log[:, 0] >= t0, 1]
        return float(np.sqrt(np.mean(e1 * e1)))

    values = dict(zip(SEEDS, pool.map(e1_rms, SEEDS)))
    base = values[SEEDS[0]]
    change = [abs(v / base - 1.0) for s, v in values.items() if s != SEEDS[0]]
    return {"e1_rms": {str(s): v for s, v in values.items()}, **_spread(list(values.values())),
            "max_change": max(change), "next_seed_change": abs(values[SEEDS[1]] / base - 1.0)}  # fmt: skip


def rig_sensing() -> dict:
    """The rig's sensing analysis (sensing.json) and what the page checks it against (module docstring)."""
    import designer
    from designer.checks.common import differentiator_in_loop
    from designer.engine import Loop
    from designer.measured import Battery
    from designer.studies.sensing import _levant_recommended, _run_lengths, sensing_analysis

    design = designer.load(RIG)
    spec = design.spec
    doc = _json(sensing_analysis(spec))
    d, ts = spec.differentiator, spec.sample_time
    L_rec = doc["recommended"]["levant"]["L"]
    rows = {r["what"]: r for r in doc["open_loop"]["rows"] if r["kind"] == "levant"}
    fit_rec = _levant_recommended(L_rec, doc["acceleration"]["reference_max"], doc["acceleration"]["check_transients"],
                                  rows["recommended"], doc["noise_m"], ts, d.lambda1, d.lambda0,
                                  doc["open_loop"]["reference_velocity_rms"])  # fmt: skip
    low = design.with_params(**{"differentiator.L": L_rec})
    n_curve, t0_curve, _, _ = _run_lengths(spec)
    with ThreadPoolExecutor(max_workers=2) as pool:
        own_f, low_f = pool.submit(Battery, spec), pool.submit(Battery, low.spec)
        world_f = pool.submit(Loop, spec)
        own, lowb = own_f.result(), low_f.result()
        in_loop = {"spec": differentiator_in_loop(own), "recommended": differentiator_in_loop(lowb)}
        starts = {"spec": _starts(own, pool), "recommended": _starts(lowb, pool)}
        world = world_f.result()
        seeds = {"spec": _seed_runs(world, n_curve, t0_curve, {}, pool),
                 "recommended": _seed_runs(world, n_curve, t0_curve, {"dif_L": L_rec}, pool)}  # fmt: skip
        # every trade-off point at the halved and doubled input gain (nominal plant, battery (a))
        eps_rec = doc["recommended"]["high_gain"]["eps"]
        observer = Battery(
            designer.load(
                RIG.read_text(encoding="utf-8").replace(
                    f"[differentiator]\nL = {d.L!r}", f'[differentiator]\nkind = "high_gain"\neps = {eps_rec!r}'
                )
            ).spec
        )
        assert observer.spec.differentiator.kind == "high_gain"
        gains = {kind: [{key: row[key], "points": _gain_points(battery, {f"dif_{key}": row[key]}, pool)}
                        for row in doc["tradeoff"][kind]]
                 for kind, key, battery in (("levant", "L", own), ("high_gain", "eps", observer))}  # fmt: skip
    for key, runs in starts.items():
        cycles = [r["amplitude"] for r in runs if r["kind"] == "limit cycle"]
        starts[key] = {"runs": runs, "all_hold": all(r["verdict"] != "fails" for r in runs),
                       "cycle_amplitude": _spread(cycles) if cycles else None}  # fmt: skip
    doc["check"] = {"L": {"spec": d.L, "recommended": L_rec}, "in_loop": in_loop, "starts": starts}
    doc["fit_at_recommended"] = fit_rec
    doc["seeds"] = {"window": [t0_curve, n_curve * ts], **seeds}
    doc["input_gain"] = {"gains": list(GAINS), "cycle_bound": own.cycle_accept, **gains}
    doc["derived"] = _derived(doc, ts, d.lambda0)
    doc["derived"]["input_gain"] = {
        kind: {"all_gains": _holding(doc["input_gain"][kind], key), "nominal_gain": _holding(doc["input_gain"][kind], key, 1.0)}
        for kind, key in (("levant", "L"), ("high_gain", "eps"))}  # fmt: skip
    rec_runs = doc["check"]["starts"]["recommended"]["runs"]
    doc["derived"]["counts"] = {  # the runs the analysis costs, and the starts the recommended L holds
        "closed_loop_runs": len(doc["tradeoff"]["levant"]) + len(doc["tradeoff"]["high_gain"]),
        "check_starts": len(rec_runs),
        "open_loop_runs": 1 + len(doc["open_loop"]["conditions"]) * len(doc["open_loop"]["rows"]),
        "recommended_other_starts_holding": sum(r["verdict"] != "fails" for r in rec_runs[1:]),
    }
    for h in doc["derived"]["input_gain"]["high_gain"].values():
        h.update(
            {f"{k}_ms": (None if h[k] is None else 1e3 * h[k]) for k in ("from", "up_to")},
            failing_ms=[1e3 * v for v in h["failing"]],
        )
    return _json(doc)


MEASUREMENTS = {"sensing_rig": rig_sensing}


# ---------------------------------------------------------------------------------------- the page's tables
def _g(v, fmt=".3g") -> str:
    """A table's figure as the pages write it (``9.31e-4``), a dash for none."""
    return formatted(v, fmt, missing="—")


def _tv(v) -> str:
    return "—" if v is None else (f"{v:.0f}" if v >= 100 else _g(v))


def _open_loop_table(doc: dict) -> str:
    conds = list(doc["open_loop"]["conditions"])
    head = (
        "| open loop: RMS(ŷ − x_d')/RMS(x_d') (slope) | "
        + " | ".join(doc["open_loop"]["conditions"][c] for c in conds)
        + " |"
    )
    lines = [head, "|---" * (len(conds) + 1) + "|"]
    for r in doc["open_loop"]["rows"]:
        if r["kind"] == "levant":
            name = f"Levant, L = {_g(r['value'])}"
        else:
            name = f"high-gain, ε = {_g(1e3 * r['value'])} ms"
        name = f"{name} ({r['what']})"
        if r["what"] == "the spec's":
            name = f"**{name}**"
        cells = [f"{_g(r['conditions'][c]['relative_rms'])} ({_g(r['conditions'][c]['slope'], '.3f')})" for c in conds]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _tradeoff_table(doc: dict) -> str:
    gains = " / ".join(f"×{c:g}" for c in doc["input_gain"]["gains"])
    head = (
        "| closed loop, the spec's world | e1 RMS [m] | max abs(e1) [mm] | TV(u)/s | RMS(ŷ − y)/RMS(y) | tracking "
        f"| battery (a), input gain {gains}: largest cycle [mm] |"
    )
    lines = [head, "|---|---|---|---|---|---|---|"]
    for kind, key in (("levant", "L"), ("high_gain", "eps")):
        rec = doc["recommended"][kind][key]
        for r, g in zip(doc["tradeoff"][kind], doc["input_gain"][kind]):
            marks = (["the spec's"] if kind == doc["kind"] and r[key] == doc["spec_parameter"].get(key) else []) + (
                ["recommended"] if r[key] == rec else []
            )
            name = f"Levant L = {_g(r['L'])}" if kind == "levant" else f"high-gain ε = {_g(1e3 * r['eps'])} ms"
            if marks:
                name = f"**{name} ({', '.join(marks)})**"
            lines.append(
                f"| {name} | {_g(r['e1_rms'], '.2e')} | {_g(1e3 * r['max_abs_e1'], '.2g')} | {_tv(r['tv_u_per_s'])} | "
                f"{_g(r['velocity_error_ratio'], '.2f')} | {'yes' if r['tracking'] else 'LOST'} | {_battery(g)} |"
            )
    return "\n".join(lines)


def _battery(g: dict) -> str:
    """The gain runs of one point: the largest steady |e1| in mm at each gain, or what failed."""

    def cell(p):
        if p["holds"]:
            return _g(1e3 * p["max_amplitude"], ".2g")
        worst = "diverges" if "diverges" in p["kinds"] else "too large" if p["max_amplitude"] is not None else "fails"
        return f"**{worst}**" if worst != "too large" else f"**{_g(1e3 * p['max_amplitude'], '.2g')}**"

    return " / ".join(cell(p) for p in g["points"])


#: the page's two tables, blocks of tools/docs_numbers.py rendered from docs/measured/sensing_rig.json
RENDER = {"sensing_open_loop": ("sensing_rig", _open_loop_table), "sensing_tradeoff": ("sensing_rig", _tradeoff_table)}
