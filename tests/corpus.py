"""Every generated file the robustness tests run over: the committed examples under generated/
and one controller per law (the six laws, the NTSM+UDE with both estimators), each with the
generated test harness, the Frama-C driver and -- where the spec has a [simulation] -- the
closed-loop simulation file."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from conftest import ROOT, make_spec, to_toml
from designer.build import build
from designer.codegen import Target
from designer.codegen.c import BACKEND as C
from designer.laws import LAWS, VARIANTS
from designer.spec import load_spec, parse_spec

SIM = {"duration": 2.0, "x0": 0.5, "reference": "sin(t)", "disturbance": "0.5 + 0.5*sin(2*t) + 0.3*sin(5*t)"}

#: corpus key -> (law, extra controller keys): every variant of the registry, with the keys it forces
LAW_VARIANTS = {v.key: (v.law, dict(v.forced)) for v in VARIANTS}
EXAMPLE_NAMES = sorted(p.name for p in (ROOT / "generated").iterdir() if p.is_dir())
KEYS = EXAMPLE_NAMES + [f"law_{k}" for k in LAW_VARIANTS]


def law_spec(key):
    law, extra = LAW_VARIANTS[key]
    ctl = {"law": law, **LAWS[law].defaults, **extra}
    doc = make_spec(**{"name": f"t_{key}", "controller": ctl, "simulation": dict(SIM)})
    return parse_spec(to_toml(doc).encode())


@dataclass
class Entry:
    key: str
    name: str
    dir: Path
    spec: object

    @property
    def controller(self) -> Path:
        return self.dir / f"{self.name}.c"

    @property
    def c_files(self) -> list[Path]:
        """Every generated C file of this entry (the controller first)."""
        names = [f"{self.name}.c", f"{self.name}_harness.c", f"{self.name}_sim.c"]
        return [self.dir / n for n in names if (self.dir / n).is_file()]


def materialise(key: str, root: Path) -> Entry:
    """The entry ``key`` in ``root/key``: the controller files (copied from generated/ for an
    example), plus harness, EVA driver and simulation file generated from the same spec."""
    d = root / key
    if key in EXAMPLE_NAMES:
        shutil.copytree(ROOT / "generated" / key, d)
        spec = load_spec(ROOT / "examples" / f"{key}.toml")
    else:
        spec = law_spec(key[len("law_"):])
        b = build(spec, run_check=False)
        d.mkdir(parents=True)
        for fname, text in b.files.items():
            (d / fname).write_text(text, encoding="utf-8")
    b = build(spec, run_check=False)
    target = Target(b.ir, spec.meta)
    extra = {**C.tool("harness", target), **C.tool("eva", target)}
    if spec.simulation is not None:
        from designer.engine import BASE_COLUMNS
        from designer.lowering import build_scenario

        columns = BASE_COLUMNS + tuple(o.name for o in b.ir.outputs)
        world = Target(b.ir, spec.meta, world=build_scenario(spec), columns=columns)
        extra.update(C.tool("sim", world))
    for fname, text in extra.items():
        (d / fname).write_text(text, encoding="utf-8")
    return Entry(key, spec.name, d, spec)
