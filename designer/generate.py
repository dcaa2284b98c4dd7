"""``designer generate``: spec -> model -> checks -> lowered step -> printers -> files.

Nothing is written unless the spec is valid and no check finds an error.  The files are staged
in a temporary directory next to the target and moved into place: a new target directory is
renamed into existence in one step; into an existing one each file is replaced atomically,
manifest.json last, so a reader that trusts the manifest never sees a mixed set.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .checks import run_checks, worst
from .codegen import BACKENDS
from .errors import DesignerError
from .lower import lower
from .model import build_model, discrete_system


@dataclass
class Build:
    spec: object
    model: object
    checks: list
    ir: object | None
    files: dict  # filename -> text (empty when a check found an error)

    @property
    def ok(self) -> bool:
        return worst(self.checks) != "error"


def build(spec, run_check=True) -> Build:
    model = build_model(spec)
    ir = lower(model)  # the measured checks run this very step: lowered once
    results = run_checks(model, ir) if run_check else []
    if worst(results) == "error":
        return Build(spec, model, results, None, {})
    meta = {"version": __version__, "name": spec.name, "spec_sha256": spec.sha256}
    files = {}
    for backend in BACKENDS.values():
        files.update(backend.generate(ir, meta))
    if spec.io is not None:
        from .codegen.c import generate_isr

        files.update(generate_isr(spec, ir, meta))
    files["manifest.json"] = manifest(spec, model, results, files)
    return Build(spec, model, results, ir, files)


def output_names(model):
    return [o for o, _, _ in discrete_system(model).outputs]


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def manifest(spec, model, results, files) -> str:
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
            "states": [st.name for st in discrete_system(model).states],
            "inputs": [i.name for i in model.inputs],
            "outputs": output_names(model),
        },
        "checks": [{k: v for k, v in r.as_dict().items() if k != "data"} for r in results],
        "spec_source": spec.source,
    }
    return json.dumps(doc, indent=2, ensure_ascii=True) + "\n"


def write_files(files: dict, out_dir, last="manifest.json") -> Path:
    """Stage ``files`` (name -> text or bytes) and move them into ``out_dir``, ``last`` last
    (see the module docstring)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DesignerError(f"--out {str(out)!r} exists and is not a directory")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    except OSError as exc:
        raise DesignerError(f"cannot write into {str(parent)!r}: {exc.strerror or exc}") from None
    try:
        for name, data in files.items():
            (stage / name).write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        if not out.exists():
            os.rename(stage, out)
            return out
        order = sorted(files, key=lambda n: n == last)
        for name in order:
            os.replace(stage / name, out / name)
    except OSError as exc:
        raise DesignerError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return out
