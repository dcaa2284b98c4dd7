"""``build(spec)``: spec -> model -> lowered step -> checks -> backends -> files and manifest.

Nothing is generated unless no check finds an error; the measured checks run the very step the
backends print (it is lowered once).  :func:`artefact_names` says which files a design has,
from the spec alone (no backend is run); ``verify`` holds a directory to the files themselves,
regenerated from the spec its manifest stores (:mod:`designer.verification.manifest`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ._version import __version__
from .checks import CheckResult, checked, worst
from .codegen import Target, artefacts, family, file_names
from .errors import DesignerError, SpecError
from .ir import StepIR
from .lowering import build_io, example_run, lower
from .measured import Battery
from .measured.robustness import RESULTS_CACHE, results_key
from .measured.robustness import start as start_measurement
from .model import Model, build_model, discrete_system
from .model.rules import param_rules
from .spec import Spec, parse_spec
from .spec.load import FMI_VERSIONS
from .util import strict_json
from .util.cache import json_stored
from .util.files import sha256

__all__ = ["Build", "build", "manifest", "artefact_names", "artefact_family", "target_of", "MANIFEST", "require_source",
           "FMU_FILE", "fmu_names", "fmu_family"]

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


def target_of(spec: Spec, ir: StepIR, model: Model | None = None) -> Target:
    """What the backends print ``spec``'s files from: its lowered step ``ir``, its preamble meta,
    with [io] the maps of the fixed-rate entry, and the rules every run-time parameter value is
    held to (:func:`designer.model.rules.param_rules` of ``model``, built from ``spec`` when not
    given), and the run of the example program (:func:`designer.lowering.example_run`)."""
    rules = param_rules(model if model is not None else build_model(spec))
    return Target(ir, spec.meta, build_io(spec) if spec.io is not None else None, rules=rules,
                  example=example_run(spec))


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


def build(spec: Spec, backends=None, run_check: bool = True) -> Build:
    """Build ``spec`` for ``backends`` (default: every one); no files when a check finds an error.

    Parameters
    ----------
    spec : designer.spec.Spec
        The design; it must be what its own source text says (:func:`require_source`), so that
        the files and the manifest describe the spec they came from.
    backends : tuple of str, optional
        Backend names of :data:`designer.codegen.BACKENDS` (default: every registered one).
    run_check : bool, optional
        Run the checks first (default; their results come from the cache when this spec was
        checked before: :func:`designer.checks.checked`, and then no battery is built); without,
        the files are generated unchecked.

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
    stored = run_check and json_stored(RESULTS_CACHE, results_key(spec)) is not None
    pending = start_measurement(spec, model, ir) if run_check and not stored else None
    results = checked(model, ir, pending=pending) if run_check else []
    battery = pending.battery if pending is not None else None
    if worst(results) == "error":
        return Build(spec, model, results, None, {}, battery)
    files = artefacts(target_of(spec, ir, model), backends)
    files[MANIFEST] = manifest(spec, model, results, files)
    return Build(spec, model, results, ir, files, battery)


def artefact_names(spec: Spec, backends=None) -> set[str]:
    """The files ``build`` writes for ``spec``, manifest included (no check is run): what each
    backend declares (:meth:`designer.codegen.Backend.file_names`)."""
    return file_names(spec.name, spec.io is not None, backends) | {MANIFEST}


def artefact_family(name: str, backends=None) -> set[str]:
    """Every file some design named ``name`` has from ``backends`` (default: every registered one;
    the ISR's only with [io]): what a regeneration removes when the new design lacks it, and what
    ``verify`` refuses as stale (:meth:`designer.codegen.Backend.family`)."""
    return family(name, backends)


#: the file of the FMU ``[export] fmu`` writes beside the controller's files, for one FMI version
FMU_FILE = "{name}_fmi{fmi}.fmu"


def fmu_names(spec: Spec) -> list[str]:
    """The FMU files ``generate`` writes for ``spec`` (its ``[export] fmu``; none without)."""
    return [FMU_FILE.format(name=spec.name, fmi=v) for v in spec.export.fmu]


def fmu_family(name: str) -> set[str]:
    """Every FMU file some design named ``name`` has (any FMI version): what a regeneration removes
    when the new design lacks it, and what ``verify`` refuses when the manifest does not list it."""
    return {FMU_FILE.format(name=name, fmi=v) for v in FMI_VERSIONS}


def manifest(spec: Spec, model: Model, results, files, extra=None) -> str:
    """``manifest.json``'s text: the spec and its hash, the generator version, every file's hash --
    the generated ``files`` (name -> text) and the ``extra`` ones (name -> bytes: the FMUs built
    from the verified files) -- the generated interface, the check results (``None``: the design was
    not checked -- a comparison law of ``designer run`` -- and ``checks`` is null)."""
    ds = discrete_system(model)
    files = {**{n: t for n, t in files.items() if n != MANIFEST}, **(extra or {})}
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
            "outputs": [o.name for o in ds.outputs],
        },
        # a check's evidence and its one-line headline are the report's, not the manifest's
        "checks": None if results is None else [{k: v for k, v in r.as_dict().items() if k not in ("data", "headline")}
                                                for r in results],
        "spec_source": spec.source,
    }
    return strict_json.dumps(doc, ensure_ascii=True) + "\n"
