"""``designer run [SPEC]``: the main job, check -> generate -> verify, with a summary."""

from __future__ import annotations

import sys
from pathlib import Path

from .checks import format_results
from .generate import build, write_files
from .spec import load_spec
from .verify import verify


def run(spec_path, out_root) -> int:
    spec = load_spec(spec_path)
    print(f"[1/3] check     {spec_path}")
    b = build(spec)
    print(format_results(b.model, b.checks))
    if not b.ok:
        print("designer: a check found an error; stopping before generation", file=sys.stderr)
        return 1
    out = Path(out_root) / spec.name
    print(f"[2/3] generate  {out}")
    write_files(b.files, out)
    print(f"[3/3] verify    {out}")
    report = verify(out)
    print(report.format())
    n_warn = sum(r.severity == "warning" for r in b.checks)
    print(
        f"\nsummary: {spec.name}: {len(b.checks)} checks ({n_warn} warning), generated {len(b.files)} files in {out}, "
        f"verify {'PASS' if report.ok else 'FAIL'} (C vs Python {report.max_cpy_rel:.3g}, "
        f"C vs model {report.max_cmodel_rel:.3g})"
    )
    return 0 if report.ok else 1
