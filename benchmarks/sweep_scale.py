"""How the sweep scales: the batched engine against the single-run loop on one core, then
aggregated closed-loop steps/s on Dask with 1 and 2 workers.

First the paper example's sweep runs (its [uncertainty] draws, each with its noise seed, the whole
scenario) on one core, interleaved: every run alone through the single-run loop
(``CompiledLoop.run_stats``) and all of them in one call of the batched engine
(``CompiledLoop.run_batch``: the same generated step, lanes of runs in vector code) -- the best
of the repeats each, the results compared run by run, to the last bit.  Lines ``identical
results (batched vs single): True`` and ``batched/single: R`` (per-core steps/s of the batched
engine over the single-run loop's).

Then the same Monte Carlo sweep (default: examples/paper_sim.toml, 400 draws, the spec's law) is run
on a local Dask cluster of 1 worker and of 2 (one per core here), and in-process without Dask.
For each: runs, steps, the seconds from the first task sent to the last result, steps/s, the
fraction of the workers' time spent outside the C loop (scheduling, serialisation, Python
around the runs), and the per-run cost.  The cluster start-up is printed apart.  From the
per-run cost it projects a 1e6-run sweep on a 64-core cluster (perfect scaling assumed beyond
the measured efficiency).  Last line ``scaling: R`` = throughput(2 workers) / throughput(1).
``--quick`` (what the test suite runs): 16 runs, one repeat, a sweep of 8 draws.

    python benchmarks/sweep_scale.py [SPEC] [--samples N] [--batch-runs N] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from designer.codegen.c import BATCH_LANES
from designer.engine import LANES, PLANT_ERROR, Loop
from designer.sim.metrics import settling_band
from designer.spec import load_spec
from designer.sweep import sweep
from designer.sweep.plan import noise_seed

ROOT = Path(__file__).resolve().parent.parent


def batched_against_single(spec, runs: int, repeats: int, seed: int = 1) -> float:
    """Print and return batched/single: per-core steps/s of the batched engine over the
    single-run loop's on ``runs`` draws of the spec's sweep (best of ``repeats``, interleaved)."""
    lp = Loop(spec)
    n = lp.samples(spec.simulation.duration)
    nominal = lp.run(n, cols=(PLANT_ERROR, "xd"))
    band = settling_band(spec, nominal[:, 0], nominal[:, 1])
    worlds = [spec.uncertainty.world(spec.uncertainty.draw(seed, d)) for d in range(runs)]
    seeds = [noise_seed(seed, d) for d in range(runs)]
    single_s = batched_s = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        single = [lp.run_stats(n, band, world=w, seed=s) for w, s in zip(worlds, seeds)]
        single_s = min(single_s, time.perf_counter() - t0)
        batched, seconds = lp.run_batch(n, band, worlds=worlds, seeds=seeds, timed=True)
        batched_s = min(batched_s, seconds)
    steps = runs * n
    same = all(a.keys() == b.keys() and all(repr(a[k]) == repr(b[k]) for k in a) for a, b in zip(single, batched))
    print(f"single-run loop: {runs} runs x {n} steps in {single_s:.3f} s = {steps / single_s:.3g} steps/s on one core")
    print(f"batched engine:  {runs} runs x {n} steps in {batched_s:.3f} s = {steps / batched_s:.3g} steps/s on one core "
          f"(blocks of {' or '.join(map(str, BATCH_LANES))} runs; flags {' '.join(lp.flags) or 'none'}; best of {repeats}, interleaved)")  # fmt: skip
    print(f"identical results (batched vs single): {same}")
    ratio = single_s / batched_s
    print(f"batched/single: {ratio:.2f}")
    return ratio


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--batch-runs", type=int, default=2 * max(BATCH_LANES), help="runs of the batched/single comparison")
    ap.add_argument("--quick", action="store_true", help="16 runs, one repeat, a sweep of 8 draws")
    args = ap.parse_args()
    if args.quick:
        args.samples, args.batch_runs = 8, 2 * LANES
    spec = load_spec(args.spec)
    batched_against_single(spec, args.batch_runs, 1 if args.quick else 3)
    sweep(spec, 4, workers=1, progress=False)  # warm-up: the loop's library into the compile cache
    rates, docs = {}, {}
    for label, workers, cluster in (("in-process", 1, False), ("dask, 1 worker", 1, True), ("dask, 2 workers", 2, True)):
        doc = sweep(spec, args.samples, workers=workers, cluster=cluster, progress=False)
        e = doc["engine"]
        docs[label] = doc
        rates[label] = e["steps_per_s"]
        print(f"{label:16s} {e['runs']} runs, {e['steps']:.3g} steps in {e['seconds']:.2f} s = {e['steps_per_s']:.3g} "
              f"steps/s; outside the C loop {100 * e['outside_c_fraction']:.1f} %; {1e3 * e['seconds'] * e['workers'] / e['runs']:.2f} "
              f"ms per run per worker; start-up {e['startup_seconds']:.2f} s; single run {e['single_run_steps_per_s']:.3g} "
              f"steps/s; efficiency {100 * e['efficiency']:.0f} %")  # fmt: skip
    one = docs["dask, 1 worker"]["engine"]
    per_run = one["seconds"] / one["runs"]
    two = docs["dask, 2 workers"]["engine"]
    eff = two["efficiency"]
    hours = 1e6 * per_run / (64 * eff) / 3600.0
    print(f"projection: 1e6 runs of this scenario on 64 cores at {per_run * 1e3:.2f} ms per run and {100 * eff:.0f} % "
          f"efficiency: {hours:.2f} h ({1e6 * per_run / 3600.0:.1f} h on one core)")  # fmt: skip
    same = all(docs[k]["laws"] == docs["in-process"]["laws"] for k in docs)
    print(f"identical results across the three backends: {same}")
    print(f"scaling: {rates['dask, 2 workers'] / rates['dask, 1 worker']:.2f}")


if __name__ == "__main__":
    main()
