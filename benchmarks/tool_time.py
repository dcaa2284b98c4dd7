"""How long the tool takes for design iteration, against the bare import of its two big libraries.

Measured in one run on this machine, each command a fresh process, runs interleaved so that a
slow spell of the machine hits all of them alike, the fastest of ``--repeat`` runs kept:

* ``import``: ``python -c "import sympy, control"`` -- the floor of any command that proves and
  analyses;
* ``check``: ``designer check SPEC`` after one warm-up run with the numbers changed (``rho``
  scaled), i.e. what a retune costs: the proofs come from the structure cache, the battery runs
  at the new numbers, the compiled loop is reused;
* ``run``: ``designer run SPEC --out DIR`` (warm caches, a fresh output directory each time);
* ``generate``: ``designer generate SPEC --out DIR`` right after ``designer check`` of the same
  spec (a new number each time, so the check is not itself a cache hit): the check results come
  from the cache (:func:`designer.checks.checked`), nothing is checked again.

R1 is the median over the runs of check / the import timed just before it (the machine's
speed drifts by tens of percent from minute to minute).  The last line is
``check/import: R1 run/import: R2`` (issue 12's goals: R1 <= 1.5, run <= 10 s
on the 2-core machine), after a line ``generate-after-check: T s`` (the best; issue 26's goal
T <= 2 s).  ``--quick`` (what the test suite runs): one repeat, no ``run``.

    python benchmarks/tool_time.py [SPEC] [--repeat N] [--no-run] [--quick]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timed(cmd, env=None) -> float:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    dt = time.perf_counter() - t0
    if res.returncode not in (0, 1):  # 1: a check found an error -- still a timing
        sys.exit(f"{' '.join(map(str, cmd))} failed: {res.stderr.strip()[-400:]}")
    return dt


def retuned(spec: Path, out: Path, factor: float) -> Path:
    """The spec with its ``rho`` scaled by ``factor``: new numbers, the same structure."""
    text = spec.read_text()
    new, n = re.subn(r"(?m)^(rho\s*=\s*)([0-9.eE+-]+)", lambda m: f"{m.group(1)}{float(m.group(2)) * factor!r}", text)
    if n != 1:
        sys.exit(f"{spec}: expected one 'rho = ...' line to retune")
    out.write_text(new)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-run", action="store_true", help="time import, check and generate only")
    ap.add_argument("--quick", action="store_true", help="one repeat, no run")
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.no_run = 1, True
    exe = shutil.which("designer") or sys.exit("the designer command is not installed")
    spec = Path(args.spec)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # a cache of this run's own: the retuned numbers are the same in every run of the benchmark,
        # so in the user's cache a second run found every check's results from the first
        env = {**os.environ, "DESIGNER_CACHE_DIR": str(tmp / "cache")}
        # warm-up: the structure's proofs and the loop's library land in the caches
        timed([exe, "check", str(retuned(spec, tmp / "warm.toml", 0.9))], env)
        times = {"import": [], "check": [], "generate": [], "run": []}
        for i in range(args.repeat):
            times["import"].append(timed([sys.executable, "-c", "import sympy, control"]))
            # a new number every time: nothing numeric can come from a cache
            checked = retuned(spec, tmp / f"c{i}.toml", 1.0 + 0.01 * (i + 1))
            times["check"].append(timed([exe, "check", str(checked)], env))
            times["generate"].append(timed([exe, "generate", str(checked), "--out", str(tmp / f"gen{i}")], env))
            if not args.no_run and i < 3:
                times["run"].append(timed([exe, "run", str(spec), "--out", str(tmp / f"run{i}")], env))
    best = {k: min(v) for k, v in times.items() if v}
    for k, v in times.items():
        if v:
            print(f"{k:7s} best {best[k]:6.2f} s   runs {' '.join(f'{x:.2f}' for x in v)}")
    # the machine's speed drifts: each check is compared with the import timed just before it,
    # and the median of those ratios is reported (the ratio of the best times is printed too)
    paired = sorted(c / i for c, i in zip(times["check"], times["import"]))
    r1 = paired[len(paired) // 2]
    print(f"check/import of the best times {best['check'] / best['import']:.2f}, paired ratios "
          f"{' '.join(f'{x:.2f}' for x in paired)}")  # fmt: skip
    print(f"generate-after-check: {best['generate']:.2f} s")
    r2 = f"{best['run'] / best['import']:.2f} ({best['run']:.1f} s)" if "run" in best else "n/a"
    print(f"check/import: {r1:.2f} run/import: {r2}")


if __name__ == "__main__":
    main()
