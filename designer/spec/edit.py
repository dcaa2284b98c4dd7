"""Editing a spec's TOML text: new values written into the document and read back as a new spec.

A changed design is always a new TOML text read again through the one spec reader
(:func:`designer.spec.parse_spec`), so it is validated as a file would be and has its own source
text and hash.  Where a bare name sits in the document is asked of the law itself
(:meth:`designer.laws.Law.key_path`): the spec layer does not know the laws' table layouts.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import SpecError
from ..laws import LAWS
from ..util.toml_write import dumps
from .source import parse_toml

__all__ = ["SCOPES", "edited_text", "locate", "toml_value"]

#: where a bare name is looked for, in this order
SCOPES = (("controller",), ("controller", "filter"), ("controller", "gains"), ("plant", "params"), ())


def _get(doc: dict, path) -> dict | None:
    d = doc
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _keys_in(doc: dict, scope) -> list:
    table = _get(doc, scope)
    if not isinstance(table, dict):
        return []
    return [list(scope) + [k] for k, v in table.items() if not isinstance(v, dict)]


def _law_path(doc: dict, name: str):
    """The key path of a gain the document does not spell yet, as the spec's law places it."""
    law_key = (_get(doc, ("controller",)) or {}).get("law")
    law = LAWS.get(law_key) if isinstance(law_key, str) else None
    if law is None or law_key == "custom":
        return None, set()
    try:
        return list(law.key_path(name)), set(law.gain_names)
    except KeyError:
        return None, set(law.gain_names)


def locate(doc: dict, name: str) -> list[str]:
    """The key path ``name`` stands for in the TOML document ``doc``.

    A dotted name is a path as written; a bare name is looked for in :data:`SCOPES` (it must be
    found in exactly one), then asked of the spec's law (:meth:`~designer.laws.Law.key_path`).

    Raises
    ------
    designer.errors.SpecError
        The name is empty, ambiguous or unknown (``.key`` is the name).
    """
    if not isinstance(name, str) or not name:
        raise SpecError(str(name), "must be a key name")
    if "." in name:
        return name.split(".")
    found = []
    for scope in SCOPES:
        table = _get(doc, scope)
        if isinstance(table, dict) and name in table and not isinstance(table[name], dict):
            if scope == ("controller",) and name == "law":
                continue
            found.append(list(scope) + [name])
    if len(found) == 1:
        return found[0]
    if len(found) > 1:
        dotted = [".".join(p) for p in found]
        raise SpecError(name, f"ambiguous: it names {' and '.join(dotted)}; give the dotted key, e.g. "
                              f"with_params(**{{{dotted[0]!r}: ...}})")  # fmt: skip
    path, law_names = _law_path(doc, name)
    if path is not None:
        return path
    known = sorted({p[-1] for scope in SCOPES for p in _keys_in(doc, scope)} - {"law"} | law_names)
    raise SpecError(name, f"unknown name: not a gain, filter setting, plant parameter or top-level key of this "
                          f"spec (known: {', '.join(known)}); a dotted key such as 'simulation.duration' names any "
                          "other")  # fmt: skip


def toml_value(name: str, value):
    """``value`` as a TOML document value (numpy scalars made Python)."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if isinstance(value, (list, tuple)):
        return [toml_value(name, v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): toml_value(name, v) for k, v in value.items()}
    raise SpecError(name, f"must be a number, string, boolean, list or table, got {type(value).__name__}")


def _assign(doc: dict, path: list[str], value, name: str) -> None:
    d = doc
    for i, k in enumerate(path[:-1]):
        nxt = d.setdefault(k, {})
        if not isinstance(nxt, dict):
            raise SpecError(".".join(path[: i + 1]), f"is not a table, so {name!r} cannot be set in it")
        d = nxt
    if value is None:
        d.pop(path[-1], None)
    else:
        d[path[-1]] = value


def edited_text(source: str, changes: Mapping, header: str) -> str:
    """``source`` (TOML text) with ``changes`` (``{name: value}``, :func:`locate`'s names; ``None``
    removes the key) applied, written back as TOML text under the comment ``header``.

    Raises
    ------
    designer.errors.SpecError
        A name cannot be located, a value is not TOML, or the document cannot be written.
    """
    doc = parse_toml(source)
    for name, value in changes.items():
        _assign(doc, locate(doc, name), toml_value(name, value), name)
    try:
        return dumps(doc, header=header)
    except (TypeError, ValueError) as exc:
        raise SpecError("spec", f"the changed spec cannot be written as TOML: {exc}") from None
