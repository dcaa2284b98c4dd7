"""How the sweep scales: aggregated closed-loop steps/s on Dask with 1 and 2 workers.

The same Monte Carlo sweep (default: examples/paper_sim.toml, 400 draws, the spec's law) is run
on a local Dask cluster of 1 worker and of 2 (one per core here), and in-process without Dask.
For each: runs, steps, the seconds from the first task sent to the last result, steps/s, the
fraction of the workers' time spent outside the C loop (scheduling, serialisation, Python
around the runs), and the per-run cost.  The cluster start-up is printed apart.  From the
per-run cost it projects a 1e6-run sweep on a 64-core cluster (perfect scaling assumed beyond
the measured efficiency).  Last line ``scaling: R`` = throughput(2 workers) / throughput(1).

    python benchmarks/sweep_scale.py [SPEC] [--samples N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from designer.spec import load_spec
from designer.sweep import sweep

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--samples", type=int, default=400)
    args = ap.parse_args()
    spec = load_spec(args.spec)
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
