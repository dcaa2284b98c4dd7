"""What the measured battery adds to ``designer check``.

Times, in one run on this machine, for one spec (default examples/paper_sim.toml):

* ``check``: the whole ``run_checks`` (proofs, linear analysis, battery, margin points);
* ``battery, cold``: building the battery's loop with an empty compile cache (printing the
  controller and the world, compiling them) and running (a)-(d);
* ``battery, warm``: the same with the library in the cache (a second ``designer check``);
* ``margin points``: (m)'s measured gain factors and extra delay;
* ``world <name>``: the battery on each other declared world (``[simulation]`` plant,
  ``[uncertainty]`` corners or draws, :mod:`designer.measured.worlds`), warm, one at a time --
  what the other worlds add (``check`` runs them in parallel with the nominal one); none for a
  spec that declares only the nominal world, whose check costs what the nominal battery costs.

The last line is ``battery: W s warm, C s cold`` -- the issue's goal is W + margin points <= 1 s.

``--quick`` (what the test suite runs): the cold and the warm battery and the margin points only.

    python benchmarks/battery_cost.py [SPEC] [--quick]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--quick", action="store_true", help="the battery and the margin points only")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        os.environ["DESIGNER_CACHE_DIR"] = cache
        from designer.checks import run_checks
        from designer.measured.robustness import margin_points, measured_robustness, world_batteries
        from designer.measured.battery import Battery
        from designer.model import build_model
        from designer.spec import load_spec

        spec = load_spec(args.spec)
        model = build_model(spec)
        freqs, amps = spec.analysis.test_signals()

        t0 = time.perf_counter()
        b = Battery(spec, model)
        t1 = time.perf_counter()
        b.run(freqs, amps)
        cold = time.perf_counter() - t0
        print(f"battery, cold: {cold:.3f} s (of which build and compile {t1 - t0:.3f} s)")

        t0 = time.perf_counter()
        b = Battery(spec, model)
        b.run(freqs, amps)
        warm = time.perf_counter() - t0
        print(f"battery, warm: {warm:.3f} s")

        t0 = time.perf_counter()
        measured_robustness(b, *margin_points(b, spec.requirements))
        pts = time.perf_counter() - t0
        print(f"margin points: {pts:.3f} s")

        if args.quick:
            print(f"battery: {warm + pts:.3f} s warm, {cold + pts:.3f} s cold")
            return
        t0 = time.perf_counter()
        others = world_batteries(b)
        print(f"other worlds: {len(others)} (built in {time.perf_counter() - t0:.3f} s)")
        for o in others:
            t0 = time.perf_counter()
            o.run(freqs, amps)
            print(f"world {o.world.name}: {time.perf_counter() - t0:.3f} s ({o.world.description})")

        t0 = time.perf_counter()
        run_checks(model)
        print(f"check: {time.perf_counter() - t0:.3f} s (all checks, the battery warm)")
        print(f"battery: {warm + pts:.3f} s warm, {cold + pts:.3f} s cold")


if __name__ == "__main__":
    main()
