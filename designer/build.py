"""``build(spec)``: spec -> model -> lowered step -> checks -> backends -> files and manifest.

Nothing is generated unless no check finds an error; the measured checks run the very step the
backends print (it is lowered once).  :func:`artefact_names` says which files a design has,
from the spec alone (no backend is run); ``verify`` holds a directory to the files themselves,
regenerated from the spec its manifest stores (:mod:`designer.verification.manifest`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field

from ._version import __version__
from .checks import CheckResult, run_checks, worst
from .codegen import BACKENDS, Target, artefacts
from .errors import DesignerError, SpecError
from .ir import StepIR, build_io, lower
from .measured import Battery
from .measured.robustness import start as start_measurement
from .model import Model, build_model, discrete_system
from .spec import Spec, parse_spec
from .util.files import sha256

__all__ = ["Build", "build", "manifest", "artefact_names", "artefact_family", "meta_of", "MANIFEST", "require_source"]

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


def require_source(spec: Spec) -> Spec:
    """``spec`` itself, when it is exactly what its own source text reads to.

    The manifest and every generated file quote ``spec.source`` and ``spec.sha256``; a spec whose
    fields were changed afterwards (``dataclasses.replace(spec, gains=...)``) would be generated
    with the new numbers under the old text and hash -- and ``verify``, which regenerates from the
    text, would then fail.  Change the text instead (:meth:`designer.Design.with_params` does).

    Parameters
    ----------
    spec : designer.spec.Spec
        A spec from :func:`designer.spec.load_spec` or :func:`designer.spec.parse_spec`.

    Returns
    -------
    designer.spec.Spec
        ``spec``, unchanged.

    Raises
    ------
    designer.errors.DesignerError
        The source text does not hash to ``spec.sha256``, is no valid spec, or reads to a spec
        whose fields differ from ``spec``'s (the differing fields are named).
    """
    data = spec.source.encode("utf-8")
    if sha256(data) != spec.sha256:
        raise DesignerError(f"spec {spec.name!r}: its source text does not hash to its sha256: the files would be "
                            "labelled with another spec's hash")  # fmt: skip
    try:
        again = parse_spec(data, origin=spec.origin)
    except SpecError as exc:
        raise DesignerError(f"spec {spec.name!r}: its source text is not a valid spec ({exc})") from None
    differ = [f.name for f in dataclasses.fields(spec) if not _same(getattr(again, f.name), getattr(spec, f.name))]
    if differ:
        raise DesignerError(f"spec {spec.name!r}: its {', '.join(differ)} {'differs' if len(differ) == 1 else 'differ'} "
                            "from what its source text says (changed with dataclasses.replace?): the files and the manifest would describe another design; "
                            "change the TOML text, e.g. with designer.load(...).with_params(...)")  # fmt: skip
    return spec


def _same(a, b) -> bool:
    """``a == b`` for the values a spec holds (a comparison that cannot be made compares reprs)."""
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 -- e.g. an array's ambiguous truth value
        return repr(a) == repr(b)


def build(spec: Spec, backends=tuple(BACKENDS), run_check: bool = True) -> Build:
    """Build ``spec`` for ``backends`` (default: every one); no files when a check finds an error.

    Parameters
    ----------
    spec : designer.spec.Spec
        The design; it must be what its own source text says (:func:`require_source`), so that
        the files and the manifest describe the spec they came from.
    backends : tuple of str, optional
        Backend names of :data:`designer.codegen.BACKENDS` (default: all).
    run_check : bool, optional
        Run the checks first (default); without, the files are generated unchecked.

    Returns
    -------
    Build
        The model, the check results and, unless a check found an error, the files.

    Raises
    ------
    designer.errors.DesignerError
        ``spec``'s fields disagree with its source text.
    """
    require_source(spec)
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
