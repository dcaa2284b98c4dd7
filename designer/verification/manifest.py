"""A generated directory, read and checked before anything in it is compiled or run.

``verify`` regenerates the design from the spec stored in the manifest (the very backends
``generate`` runs, :func:`designer.codegen.artefacts`; no check is run) -- the C and the Python
reference, which it runs, and every other registered backend whose files the manifest lists --
and holds the directory to the result, never to the manifest alone: it refuses a directory whose manifest lacks a file
the design has or lists another, whose spec does not hash to the recorded ``spec_sha256``, whose
recorded hashes are not those of the regenerated files (a manifest re-hashed after an edit), or
whose files differ from the regenerated ones; stale files of an earlier design (a
``<name>_isr.c`` after ``[io]`` was removed) are refused too.  The FMUs of ``[export] fmu``, built
from the checked files, are held to their hashes in the manifest and must ship the verified C
byte for byte (an edited FMU is refused, and so is an FMU file the manifest does not list); any
other file in DIR -- no product of generate, a ``build/`` folder of the user's -- is ignored.  Only the checked bytes are used afterwards -- written into a private directory to be
compiled (DIR is never on an include path), the reference executed from memory.

A manifest that is not what ``generate`` writes -- not a regular file, over
:data:`MAX_MANIFEST_BYTES`, not UTF-8, not JSON, nested deeper than :data:`MAX_MANIFEST_DEPTH`,
a key twice, a field of the wrong type, text that is not Unicode -- is refused with one line.
"""

from __future__ import annotations

import io
import json
import os
import re
import stat
import types
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..build import MANIFEST, artefact_family, fmu_family, fmu_names, target_of
from ..codegen import BACKENDS, artefacts
from ..codegen.c import BACKEND as C
from ..codegen.python import BACKEND as PY
from ..errors import DesignerError, SpecError, printable
from ..ir import StepIR
from ..lowering import lower
from ..model import Model, build_model
from ..spec import MAX_SPEC_BYTES, Spec, parse_spec
from ..util.files import sha256
from .reference import load_reference

__all__ = ["Generated", "load_generated", "MAX_MANIFEST_BYTES", "MAX_MANIFEST_DEPTH"]

#: the largest manifest read: the largest spec, JSON-escaped, and the rest
MAX_MANIFEST_BYTES = 4 * MAX_SPEC_BYTES + 1024 * 1024
#: the deepest nesting of arrays and objects a manifest may have (``generate`` writes 4)
MAX_MANIFEST_DEPTH = 32
#: the largest FMU read (a controller FMU is tens of kilobytes)
MAX_FMU_BYTES = 64 * 1024 * 1024
_HEX64 = re.compile(r"[0-9a-f]{64}\Z")
#: the backends whose files every verified directory has: the C is compiled and run, the
#: Python reference run beside it
REQUIRED_BACKENDS = ("c", "python")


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
            self._reference = load_reference(self.text(PY.file("reference", self.spec.name)), self.spec.name)
        return self._reference


def _q(text) -> str:
    """``text`` quoted, on one line (control characters and lone surrogates escaped)."""
    return f"'{printable(str(text))}'"


def _read_limited(path: Path, limit: int, what: str = "") -> bytes | None:
    """At most ``limit`` bytes of the regular file ``path``; None when it holds more.  Opened
    without blocking and checked on the open descriptor: a FIFO, device or directory (also one
    swapped in after a check) is refused, never read."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise DesignerError(f"cannot read {_q(path)}: it is missing{what}") from None
    except OSError as exc:
        raise DesignerError(f"cannot read {_q(path)}: {exc.strerror or exc}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise DesignerError(f"cannot read {_q(path)}: it is not a regular file")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise DesignerError(f"cannot read {_q(path)}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    return None if len(data) > limit else data


def _depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON ``text`` outside its strings, in linear time
    (on a valid prefix it is the depth the JSON parser reaches: a quote after an odd number of
    backslashes is escaped)."""
    b = np.frombuffer(text.encode("utf-8", "replace"), dtype=np.uint8)
    if b.size == 0:
        return 0
    bs = b == ord("\\")
    run = np.cumsum(bs)
    run = run - np.maximum.accumulate(np.where(bs, 0, run))  # backslashes ending at each position
    before = np.concatenate(([0], run[:-1]))
    quote = (b == ord('"')) & (before % 2 == 0)
    outside = np.cumsum(quote) % 2 == 0  # for a bracket: an even number of quotes before it
    step = (((b == ord("[")) | (b == ord("{"))).astype(np.int64) - ((b == ord("]")) | (b == ord("}")))) * outside
    return int(np.cumsum(step).max(initial=0))


class _Duplicate(Exception):
    pass


def _unique_keys(pairs):
    doc = {}
    for k, v in pairs:
        if k in doc:
            raise _Duplicate(k)
        doc[k] = v
    return doc


def _is_text(s: str) -> bool:
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate: JSON allows it, no file or spec holds it
        return False
    return True


def _read_manifest(mpath: Path) -> dict:
    data = _read_limited(mpath, MAX_MANIFEST_BYTES, ": not a designer output directory")
    if data is None:
        raise DesignerError(f"{_q(mpath)} is larger than {MAX_MANIFEST_BYTES} bytes: not a designer manifest")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise DesignerError(f"{_q(mpath)} is not UTF-8 text: not a designer manifest") from None
    if _depth(text) > MAX_MANIFEST_DEPTH:
        raise DesignerError(f"{_q(mpath)} nests deeper than {MAX_MANIFEST_DEPTH} levels: not a designer manifest")
    try:
        man = json.loads(text, object_pairs_hook=_unique_keys)
    except _Duplicate as dup:
        raise DesignerError(f"{_q(mpath)} has the key {_q(dup.args[0][:60])} twice: not a designer manifest") from None
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        where = f" (line {exc.lineno}, column {exc.colno})" if isinstance(exc, json.JSONDecodeError) else ""
        raise DesignerError(f"{_q(mpath)} is not valid JSON{where}: not a designer manifest") from None
    if not isinstance(man, dict):
        raise DesignerError(f"{_q(mpath)} is not a JSON object: not a designer manifest")
    for key, kind in (("files", dict), ("spec_source", str), ("name", str), ("spec_sha256", str), ("version", str)):
        value = man.get(key)
        if not isinstance(value, kind):
            got = "missing" if key not in man else f"a JSON {_json_kind(value)}"
            raise DesignerError(f"{_q(mpath)}: {key!r} must be a JSON {_json_kind(kind())}, got {got}: not a "
                                "designer manifest")  # fmt: skip
        if isinstance(value, str) and not _is_text(value):
            raise DesignerError(f"{_q(mpath)}: {key!r} holds a lone surrogate (\\ud800-\\udfff): not a designer manifest")
    return man


def _json_kind(v) -> str:
    if v is None:
        return "null"
    return {bool: "boolean", int: "number", float: "number", str: "string", list: "array", dict: "object"}.get(
        type(v), type(v).__name__)  # fmt: skip


def _checked_fmus(d: Path, mpath: Path, man: dict, spec: Spec, fmus: set, files: dict) -> dict:
    """``{name: bytes}`` of the FMUs the manifest lists, each the file its hash says and shipping the
    verified controller sources (``files``) byte for byte; refused otherwise."""
    asked = set(fmu_names(spec))
    extra = sorted(printable(n) for n in fmus - asked)
    if extra:
        raise DesignerError(f"{_q(mpath)} lists {', '.join(extra)}, which this design does not have ([export] fmu): "
                            "regenerate the directory")  # fmt: skip
    out = {}
    for name in sorted(fmus):
        digest = man["files"][name]
        if not isinstance(digest, str) or not _HEX64.match(digest):
            raise DesignerError(f"{_q(mpath)}: the hash of {name} is not a sha256")
        data = _read_limited(d / name, MAX_FMU_BYTES)
        if data is None:
            raise DesignerError(f"{name} is larger than {MAX_FMU_BYTES} bytes: not the FMU generate wrote")
        if sha256(data) != digest:
            raise DesignerError(f"{name} is not the FMU generate wrote (its hash is not the manifest's): it was edited; "
                                "regenerate the directory")  # fmt: skip
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as zf:
                # what an FMU ships: the controller's header and source (not the ISR, not the example)
                shipped = {n: zf.read(f"sources/{n}") for n in (C.file("header", spec.name), C.file("source", spec.name))}
        except (zipfile.BadZipFile, KeyError, OSError, RuntimeError, ValueError):
            raise DesignerError(f"{name} is not an FMU of this design (no zip with its sources): it was edited; "
                                "regenerate the directory") from None
        differ = sorted(n for n, b in shipped.items() if b != files[n])
        if differ:
            raise DesignerError(f"{name} ships a {', '.join(differ)} that is not the verified one: it was edited; "
                                "regenerate the directory")  # fmt: skip
        out[name] = data
    return out


def load_generated(out_dir) -> Generated:
    """Read and check ``out_dir`` (module docstring)."""
    d = Path(out_dir)
    if not d.is_dir():
        raise DesignerError(f"{_q(d)} is not a directory")
    mpath = d / MANIFEST
    man = _read_manifest(mpath)
    spec, model, ir = _stored_design(mpath, man)
    # what generate writes for this spec: the files the design has, and their bytes
    listed = set(man["files"]) - {MANIFEST}
    fmus = listed & fmu_family(spec.name)  # built from the checked files: held to their hashes below
    listed -= fmus
    # the backends the directory was generated with: those verify runs, and any other whose files are listed
    backends = tuple(b for b, backend in BACKENDS.items()
                     if b in REQUIRED_BACKENDS or listed & set(backend.family(spec.name)))  # fmt: skip
    regenerated = {n: t.encode("utf-8") for n, t in artefacts(target_of(spec, ir, model), backends).items()}
    expected = set(regenerated)
    _refuse_other_listing(mpath, listed, expected)
    files = _checked_files(d, mpath, man, regenerated)
    files.update(_checked_fmus(d, mpath, man, spec, fmus, files))
    _refuse_stale(d, spec, expected, fmus)
    return Generated(d, man, spec, model, ir, files)


def _stored_design(mpath: Path, man: dict):
    """``(spec, model, ir)`` of the spec stored in the manifest, which this version wrote and
    whose recorded hash and name it has; refused otherwise."""
    if man["version"] != __version__:
        raise DesignerError(f"{_q(mpath)} was written by designer {printable(man['version'])[:40]}, this is "
                            f"{__version__}: regenerate the directory with this version")  # fmt: skip
    source = man["spec_source"]
    if sha256(source) != man["spec_sha256"]:
        raise DesignerError(f"{_q(mpath)}: spec_source does not hash to spec_sha256: the manifest was edited")
    try:
        spec = parse_spec(source.encode("utf-8"), origin=str(mpath))
        model = build_model(spec)
        ir = lower(model)
    except SpecError as exc:
        raise DesignerError(f"the spec stored in the manifest is invalid: {exc}") from None
    if man["name"] != spec.name:
        raise DesignerError(f"{_q(mpath)}: name {_q(man['name'][:60])} is not the stored spec's {spec.name!r}")
    return spec, model, ir


def _refuse_other_listing(mpath: Path, listed: set, expected: set) -> None:
    """Refuse a manifest whose files (``listed``, FMUs apart) are not those the design has."""
    if listed != expected:
        missing, extra = sorted(expected - listed), sorted(printable(n) for n in listed - expected)
        what = "; ".join(x for x in (f"lacks {', '.join(missing)}" if missing else "",
                                     f"lists {', '.join(extra)[:200]}, which this design does not have" if extra
                                     else "") if x)  # fmt: skip
        raise DesignerError(f"{_q(mpath)} {what}: regenerate the directory")


def _checked_files(d: Path, mpath: Path, man: dict, regenerated: dict) -> dict:
    """``{name: bytes}`` of the design's files in ``d``, each byte for byte the ``regenerated`` one
    and recorded with its hash; refused otherwise."""
    files = {}
    for name in sorted(regenerated):
        digest, want = man["files"][name], regenerated[name]
        if not isinstance(digest, str) or not _HEX64.match(digest):
            raise DesignerError(f"{_q(mpath)}: the hash of {name} is not a sha256")
        data = _read_limited(d / name, len(want))  # a longer file is not the generated one
        if data is None or data != want:
            raise DesignerError(f"{name} is not what designer {__version__} generates from the stored spec (hash "
                                "mismatch): it was edited, or written by another build of designer; regenerate the "
                                "directory")  # fmt: skip
        if digest != sha256(want):
            raise DesignerError(f"{_q(mpath)}: the hash recorded for {name} is not that of the generated file: the "
                                "manifest was edited")  # fmt: skip
        files[name] = data
    return files


def _refuse_stale(d: Path, spec: Spec, expected: set, fmus: set) -> None:
    """Refuse a file in ``d`` that generate writes for some design of this name, but not for this one."""
    # an ISR after [io] was removed, an FMU the manifest does not list: refused; any other file is
    # no product of generate and is ignored (nothing in DIR is compiled or imported), a build/
    # folder included
    family = artefact_family(spec.name) | fmu_family(spec.name)
    stale = sorted(n for n in family - expected - fmus if os.path.lexists(d / n))
    if stale:
        raise DesignerError(f"{', '.join(stale)} in {_q(d)} is not part of this design (stale from an earlier "
                            "one?): remove it or regenerate into an empty directory")  # fmt: skip
