"""``build(spec)``: spec -> model -> lowered step -> checks -> backends -> files and manifest.

Nothing is generated unless no check finds an error; the measured checks run the very step the
backends print (it is lowered once).  :func:`artefact_names` says which files a design has,
from the spec alone -- what ``verify`` holds a directory to.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from ._version import __version__
from .checks import CheckResult, run_checks, worst
from .codegen import BACKENDS, Target, artefacts
from .ir import StepIR, build_io, lower
from .measured import Battery
from .measured.robustness import start as start_measurement
from .model import Model, build_model, discrete_system
from .spec import Spec
from .util.files import sha256

__all__ = ["Build", "build", "manifest", "artefact_names", "artefact_family", "meta_of", "MANIFEST"]

MANIFEST = "manifest.json"


@dataclass
class Build:
    """A built design: its model, lowered step, check results and files."""

    spec: Spec
    model: Model
    checks: list[CheckResult]
    ir: StepIR | None
    files: dict = field(default_factory=dict)  # file name -> text (empty when a check found an error)
    #: the measured battery the checks ran (its runs are remembered: a claim asks again for free)
    battery: Battery | None = None

    @property
    def ok(self) -> bool:
        return worst(self.checks) != "error"


def meta_of(spec: Spec) -> dict:
    """What every generated file's preamble quotes."""
    return {"version": __version__, "name": spec.name, "spec_sha256": spec.sha256}


def target_of(spec: Spec, ir: StepIR) -> Target:
    return Target(ir, meta_of(spec), build_io(spec) if spec.io is not None else None)


def build(spec: Spec, backends=tuple(BACKENDS), run_check: bool = True) -> Build:
    """Build ``spec`` for ``backends`` (default: every one); no files when a check finds an error."""
    model = build_model(spec)
    ir = lower(model)  # the measured checks run this very step: lowered once
    pending = start_measurement(spec, model, ir) if run_check else None
    results = run_checks(model, ir, pending=pending) if run_check else []
    battery = pending.battery if pending is not None else None
    if worst(results) == "error":
        return Build(spec, model, results, None, {}, battery)
    files = artefacts(target_of(spec, ir), backends)
    files[MANIFEST] = manifest(spec, model, results, files)
    return Build(spec, model, results, ir, files, battery)


def artefact_names(spec: Spec, backends=tuple(BACKENDS)) -> set[str]:
    """The files ``build`` writes for ``spec``, manifest included (no check is run)."""
    names = {f"{spec.name}.h", f"{spec.name}.c"} if "c" in backends else set()
    if "c" in backends and spec.io is not None:
        names |= {f"{spec.name}_isr.h", f"{spec.name}_isr.c"}
    if "python" in backends:
        names.add(f"{spec.name}_ref.py")
    return names | {MANIFEST}


def artefact_family(name: str) -> set[str]:
    """Every controller file some design named ``name`` has (the ISR's only with [io]): what a
    regeneration removes when the new design lacks it, and what ``verify`` refuses as stale."""
    return {f"{name}{suffix}" for suffix in (".h", ".c", "_isr.h", "_isr.c", "_ref.py")}


def manifest(spec: Spec, model: Model, results, files) -> str:
    """``manifest.json``'s text: the spec and its hash, the generator version, every file's hash, the
    generated interface, the check results (``None``: the design was not checked -- a comparison
    law of ``designer run`` -- and ``checks`` is null)."""
    ds = discrete_system(model)
    doc = {
        "generator": "designer",
        "version": __version__,
        "name": spec.name,
        "law": spec.law,
        "precision": spec.precision,
        "spec_sha256": spec.sha256,
        "files": {name: sha256(text) for name, text in sorted(files.items())},
        "interface": {
            "params": [p.name for p in model.params],
            "states": [st.name for st in ds.states],
            "inputs": [i.name for i in model.inputs],
            "outputs": [o for o, _, _ in ds.outputs],
        },
        "checks": None if results is None else [{k: v for k, v in r.as_dict().items() if k != "data"} for r in results],
        "spec_source": spec.source,
    }
    return json.dumps(doc, indent=2, ensure_ascii=True) + "\n"
