"""Measure the numbers docs/ states, write them to docs/measured/, and refresh the pages.

Each module of ``tools/measurements/`` maps measurement names to functions
(``MEASUREMENTS = {"name": function}``); a function runs the tool (its API or its commands) and
returns a JSON document, written to ``docs/measured/<name>.json``.  The pages cite its values with
``<!--m name/key/... FMT-->...<!--/m-->`` markers (tools/docs_numbers.py), which are rewritten
afterwards -- so a page can state only what a run produced, and a re-run replaces every figure at once.

    python tools/measure_docs.py --list            # the measurements and their modules
    python tools/measure_docs.py NAME [NAME ...]   # measure these, then rewrite the pages' markers
    python tools/measure_docs.py --all             # every measurement (tens of minutes)
    python tools/measure_docs.py NAME --out DIR    # write DIR/NAME.json only (the pages are left alone)
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import docs_numbers


def registry() -> dict:
    """name -> (module file, function) over every module of tools/measurements/."""
    out = {}
    for path in sorted((HERE / "measurements").glob("*.py")):
        spec = importlib.util.spec_from_file_location(f"_measurements_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        for name, fn in module.MEASUREMENTS.items():
            if name in out:
                raise SystemExit(f"measurement {name!r} is defined in {out[name][0].name} and {path.name}")
            out[name] = (path, fn)
    return out


def strict(value):
    """JSON without NaN or infinity (a non-finite figure is null, as the tool's metrics are)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    return value


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--out", type=Path, help="write the JSON here instead of docs/measured/ (pages untouched)")
    args = ap.parse_args(argv)
    reg = registry()
    if args.list:
        for name, (path, fn) in reg.items():
            print(f"{name:32s} tools/measurements/{path.name}: {(fn.__doc__ or '').strip().splitlines()[0] if fn.__doc__ else ''}")
        return 0
    names = list(reg) if args.all else args.names
    unknown = [n for n in names if n not in reg]
    if unknown or not names:
        ap.error(f"unknown measurement(s) {', '.join(unknown)}" if unknown else "name a measurement, or --all")
    out = args.out or docs_numbers.MEASURED
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        t0 = time.perf_counter()
        doc = strict(reg[name][1]())
        tmp = out / f".{name}.json.tmp"
        tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        tmp.replace(out / f"{name}.json")
        print(f"{name}: {time.perf_counter() - t0:.1f} s -> {out / (name + '.json')}", file=sys.stderr)
    if args.out is None:
        docs_numbers._measured.cache_clear()
        print(f"{docs_numbers.update(names=set(names))} marker(s) rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
