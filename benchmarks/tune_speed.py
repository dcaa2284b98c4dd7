"""How fast ``designer tune`` is, and the paper example's tuned six-law table.

Runs ``designer tune SPEC --law all --budget N --seed S --workers W`` (default: the paper example,
200 evaluations per law, seed 1, 2 workers; the target is 15 minutes on a 2-core machine) and
prints the evaluations per second, the fraction of the workers' time spent in the C loop, the wall
time and the tuned table.  Then the fair comparison: ``simulate --compare all`` at the hand gains
and with ``--tuned DIR``, and the three comparison claims (l2_best, low_amplitude_u, smooth_u)
judged on each.

Without ``--quick`` the numbers are written to ``docs/measured/tune_paper_sim.json`` and the
generated block of ``docs/tuning.md`` (between its ``tune_paper_sim`` markers) is rewritten from
that file -- the page's numbers are never typed by hand; tests/test_tune.py checks the block
against the file.  ``--quick``: 8 evaluations of the spec's own law only, nothing written.

    python benchmarks/tune_speed.py [SPEC] [--budget N] [--seed S] [--workers W] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from designer.util.numbers import number

ROOT = Path(__file__).resolve().parent.parent
MEASURED = ROOT / "docs" / "measured" / "tune_paper_sim.json"
PAGE = ROOT / "docs" / "tuning.md"
BEGIN, END = "<!-- tune_paper_sim: begin (benchmarks/tune_speed.py writes this block) -->", "<!-- tune_paper_sim: end -->"
CLAIMS = ("l2_best", "low_amplitude_u", "smooth_u")


def _f(x, spec=".4g") -> str:
    return number(x, spec)


def _gains(table: dict, prefix: str = "") -> str:
    parts = []
    for k, v in table.items():
        if isinstance(v, dict):
            parts.append(_gains(v, f"{prefix}{k}."))
        elif k not in ("estimator", "order"):
            parts.append(f"{prefix}{k} = {_f(v) if isinstance(v, float) else v}")
    return ", ".join(p for p in parts if p)


def render(doc: dict) -> str:
    """The generated block of docs/tuning.md from the measured document (module docstring)."""
    eng = doc["tune"]["engine"]
    lines = [
        (f"`designer tune {doc['spec']} --law all --budget {doc['budget']} --seed {doc['seed']} --workers "
         f"{doc['workers']}`: {eng['evaluations']} evaluations in {doc['seconds']:.0f} s wall "
         f"({_f(eng['evaluations_per_s'], '.3g')} evaluations/s in the search, {_f(eng['c_fraction'], '.0%')} of "
         "the workers' time in the C loop)."),
        "",
        "| law | J hand | J tuned | J held out | l2(e1) hand | l2(e1) tuned | TV(u)/s tuned | max\\|u\\| tuned | at a limit | tuned gains |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, law in doc["tune"]["laws"].items():
        hand = doc["hand"]["laws"].get(key, {})
        tuned = doc["tuned"]["laws"].get(key, {})
        held = ((law.get("held_out") or {}).get("tuned") or {}).get("objective")
        gains = _gains(tuned.get("gains") or {}) if law["feasible"] else f"infeasible: {law['binding']['text']}"
        lines.append(f"| {law['label']} | {_f(law['initial_objective'])} | {_f(law['objective'])} | {_f(held)} | "
                     f"{_f(hand.get('l2'))} | {_f(tuned.get('l2'))} | {_f(tuned.get('tv_u_per_s'))} | "
                     f"{_f(tuned.get('max_abs_u'))} | {_f(tuned.get('saturated_fraction'), '.1%')} | {gains} |")  # fmt: skip
    lines += ["", "| claim | hand gains | tuned gains (same protocol for every law) |", "| --- | --- | --- |"]
    for cid in CLAIMS:
        lines.append(f"| `{cid}` | {doc['hand']['claims'][cid]} | {doc['tuned']['claims'][cid]} |")
    return "\n".join(lines)


def _comparison(spec, tuned):
    """``simulate --compare all``'s laws (gains, metrics) and the comparison claims' verdicts."""
    from designer.sim import simulate
    from designer.studies.claims import comparison_claims

    with tempfile.TemporaryDirectory() as work:
        sim = simulate(spec, compare_all=True, out_dir=work, python_check=False, reference=False, progress=False,
                       figures_on=False, checks=False, tuned=tuned)  # fmt: skip
    keep = ("l2", "l2_transient", "l2_steady", "l2_surface", "tv_u_per_s", "max_abs_u", "saturated_fraction", "gains")
    return {"laws": {k: {n: m.get(n) for n in keep} for k, m in sim["laws"].items()},
            "claims": {c["id"]: c["verdict"] for c in comparison_claims(spec, sim)}}  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default="examples/paper_sim.toml")
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="8 evaluations of the spec's own law; nothing written")
    args = ap.parse_args()
    budget = 8 if args.quick else args.budget
    from designer.cli import main as designer
    from designer.sim.tuned import load_tuned
    from designer.spec import load_spec

    with tempfile.TemporaryDirectory(prefix="tune-speed-") as tmp:
        # a cache of this run's own: with the same seed every run checks the same candidates, whose
        # results a previous run left in the user's cache
        os.environ["DESIGNER_CACHE_DIR"] = str(Path(tmp) / "cache")
        out = Path(tmp) / "tuned"
        t0 = time.perf_counter()
        laws = [] if args.quick else ["--law", "all"]  # quick: the spec's own law (the same code path)
        code = designer(["tune", str(ROOT / args.spec), *laws, "--budget", str(budget), "--seed",
                         str(args.seed), "--workers", str(args.workers), "--out", str(out)])  # fmt: skip
        seconds = time.perf_counter() - t0
        if code not in (0, 1):
            return code
        tune_doc = json.loads((out / "tune.json").read_text())
        spec = load_spec(ROOT / args.spec)
        hand = _comparison(spec, None)
        tuned = _comparison(spec, load_tuned(out, spec))
    eng = tune_doc["engine"]
    print(f"tune: {eng['evaluations']} evaluations in {seconds:.1f} s wall ({eng['search_seconds']:.1f} s searching): "
          f"{eng['evaluations_per_s']:.3g} evaluations/s, {100 * eng['c_fraction']:.0f} % of the workers' time in C "
          f"({eng['backend']}, {eng['workers']} workers); target 900 s for --budget 200: "
          f"{'met' if seconds <= 900 or budget != 200 else 'MISSED'}")  # fmt: skip
    for v in tune_doc["laws"].values():
        v.pop("history")  # the measured file keeps the result, not every candidate
    doc = {"spec": args.spec, "budget": budget, "seed": args.seed, "workers": args.workers, "seconds": seconds,
           "tune": tune_doc, "hand": hand, "tuned": tuned}  # fmt: skip
    block = render(doc)
    print(block)
    if not args.quick:
        MEASURED.parent.mkdir(parents=True, exist_ok=True)
        MEASURED.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        page = PAGE.read_text(encoding="utf-8")
        new, n = re.subn(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: f"{BEGIN}\n{block}\n{END}", page, flags=re.DOTALL)
        if n != 1:
            print(f"{PAGE}: the markers of the generated block are missing", file=sys.stderr)
            return 1
        PAGE.write_text(new, encoding="utf-8")
        print(f"wrote {MEASURED.relative_to(ROOT)} and the block of {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
