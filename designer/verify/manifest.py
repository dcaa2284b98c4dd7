"""A generated directory, read and checked before anything in it is compiled or run.

``verify`` knows from the spec stored in the manifest which files the design has (the generator's
:func:`~designer.build.artefact_names`, never the manifest's own list alone): it refuses a
directory whose manifest lacks any of them or lists others, whose spec does not hash to the
recorded ``spec_sha256``, or whose files' hashes differ; stale files of an earlier design (a
``<name>_isr.c`` after ``[io]`` was removed) are refused too.  Only the bytes whose hashes were
checked are used afterwards -- compiled in a private directory, loaded from memory.
"""

from __future__ import annotations

import json
import re
import types
from dataclasses import dataclass, field
from pathlib import Path

from ..build import MANIFEST, artefact_family, artefact_names
from ..errors import DesignerError, SpecError
from ..ir import StepIR, lower
from ..model import Model, build_model
from ..spec import MAX_SPEC_BYTES, Spec, parse_spec
from ..util.files import sha256
from .reference import load_reference

__all__ = ["Generated", "load_generated", "MAX_MANIFEST_BYTES"]

MAX_MANIFEST_BYTES = 4 * MAX_SPEC_BYTES + 1024 * 1024
_HEX64 = re.compile(r"[0-9a-f]{64}\Z")


@dataclass
class Generated:
    """A checked output directory: its spec, model, lowered step and the verified file bytes."""

    dir: Path
    manifest: dict
    spec: Spec
    model: Model
    ir: StepIR
    files: dict = field(default_factory=dict)  # name -> verified bytes
    _reference: types.ModuleType | None = field(default=None, repr=False)

    def has(self, name: str) -> bool:
        """Whether the design has the file ``name``."""
        return name in self.files

    def text(self, name: str) -> str:
        """The verified text of ``name``."""
        return self.files[name].decode("utf-8")

    @property
    def reference(self):
        """The Python reference module, executed from its verified text."""
        if self._reference is None:
            self._reference = load_reference(self.text(f"{self.spec.name}_ref.py"), self.spec.name)
        return self._reference


def _read_limited(path: Path, limit: int) -> bytes:
    if not path.is_file():
        raise DesignerError(f"cannot read {str(path)!r}: it is missing or not a regular file")
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise DesignerError(f"{str(path)!r} is larger than {limit} bytes: not a designer manifest")
    return data


def load_generated(out_dir) -> Generated:
    """Read and check ``out_dir`` (module docstring)."""
    d = Path(out_dir)
    if not d.is_dir():
        raise DesignerError(f"{str(d)!r} is not a directory")
    mpath = d / MANIFEST
    try:
        man = json.loads(_read_limited(mpath, MAX_MANIFEST_BYTES).decode("utf-8"))
    except OSError as exc:
        raise DesignerError(f"cannot read {str(mpath)!r}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise DesignerError(f"{str(mpath)!r} is not valid JSON: {type(exc).__name__}") from None
    if not isinstance(man, dict):
        raise DesignerError(f"{str(mpath)!r} is not a JSON object: not a designer output directory")
    for key, kind in (("files", dict), ("spec_source", str), ("name", str), ("spec_sha256", str)):
        if not isinstance(man.get(key), kind):
            raise DesignerError(f"{str(mpath)!r}: {key!r} is missing or not a {kind.__name__}: not a designer output "
                                "directory")  # fmt: skip
    source = man["spec_source"]
    if sha256(source) != man["spec_sha256"]:
        raise DesignerError(f"{str(mpath)!r}: spec_source does not hash to spec_sha256: the manifest was edited")
    try:
        spec = parse_spec(source.encode("utf-8"), origin=str(mpath))
    except SpecError as exc:
        raise DesignerError(f"the spec stored in the manifest is invalid: {exc}") from None
    if man["name"] != spec.name:
        raise DesignerError(f"{str(mpath)!r}: name {man['name']!r} is not the stored spec's {spec.name!r}")
    expected = artefact_names(spec) - {MANIFEST}
    listed = set(man["files"]) - {MANIFEST}
    if listed != expected:
        missing, extra = sorted(expected - listed), sorted(listed - expected)
        what = "; ".join(x for x in (f"lacks {', '.join(missing)}" if missing else "",
                                     f"lists {', '.join(extra)}, which this design does not have" if extra else "") if x)
        raise DesignerError(f"{str(mpath)!r} {what}: regenerate the directory")
    files = {}
    for name in sorted(expected):
        digest = man["files"][name]
        if not isinstance(digest, str) or not _HEX64.match(digest):
            raise DesignerError(f"{str(mpath)!r}: the hash of {name} is not a sha256")
        data = _read_limited(d / name, MAX_MANIFEST_BYTES)
        if sha256(data) != digest:
            raise DesignerError(f"{name} differs from what was generated (hash mismatch): regenerate it")
        files[name] = data
    # a file generate writes for some design of this name, but not for this one (an ISR after [io]
    # was removed): refused; any other file is ignored (nothing in DIR is compiled or imported)
    stale = sorted(n for n in artefact_family(spec.name) - expected if (d / n).exists())
    if stale:
        raise DesignerError(f"{', '.join(stale)} in {str(d)!r} is not part of this design (stale from an earlier "
                            "one?): remove it or regenerate into an empty directory")  # fmt: skip
    model = build_model(spec)
    return Generated(d, man, spec, model, lower(model), files)
