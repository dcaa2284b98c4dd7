"""Editing a spec's TOML text: new values written into the document and read back as a new spec.

A changed design is always a new TOML text read again through the one spec reader
(:func:`designer.spec.parse_spec`), so it is validated as a file would be and has its own source
text and hash.  Where a bare name sits in the document is asked of the law itself
(:meth:`designer.laws.Law.key_path`): the spec layer does not know the laws' table layouts.
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Mapping

import numpy as np

from ..errors import SpecError
from ..laws import LAWS
from ..util.toml_write import dumps
from .source import parse_toml

__all__ = ["SCOPES", "edited_in_place", "edited_text", "locate", "toml_value"]

#: where a bare name is looked for, in this order: the tables the registry's laws keep their gains in
#: (:attr:`designer.laws.Law.gain_tables`), the plant's parameters, the top level
SCOPES = tuple(dict.fromkeys(t for law in LAWS.values() for t in law.gain_tables)) + (("plant", "params"), ())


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
    if law is None:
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


# --------------------------------------------------------------------------- edits in the text itself
_HEADER_LINE = re.compile(r"\s*\[(?!\[)([^\[\]]+)\]\s*(#.*)?\Z")


def _literal(value) -> str:
    """``value`` as TOML writes it (the writer's own spelling: floats by ``repr``)."""
    return dumps({"v": toml_value("v", value)}).split(" = ", 1)[1].strip()


def _flat(doc: dict, prefix=()) -> dict:
    out = {}
    for k, v in doc.items():
        if isinstance(v, dict):
            out.update(_flat(v, prefix + (k,)))
        else:
            out[prefix + (k,)] = v
    return out


def _header_path(line: str) -> tuple | None:
    """The table a ``[a.b]`` header line opens (None for another line; arrays of tables are not
    headers this editor moves in)."""
    m = _HEADER_LINE.match(line)
    if m is None:
        return None
    try:
        doc = tomllib.loads(f"[{m.group(1)}]")
    except tomllib.TOMLDecodeError:
        return None
    path = []
    while isinstance(doc, dict) and len(doc) == 1:
        (k, doc), = doc.items()
        path.append(k)
    return tuple(path)


def _key_line(line: str):
    """``(key path, end of the value, comment)`` of a one-line ``key = value  # comment``, or None:
    the value ends where the longest prefix before a ``#`` reads as exactly one key."""
    cuts = [i for i, ch in enumerate(line) if ch == "#"] + [len(line)]
    for cut in cuts:
        head = line[:cut]
        if "=" not in head:
            continue
        try:
            doc = tomllib.loads(head)
        except tomllib.TOMLDecodeError:
            continue
        flat = _flat(doc)
        if len(flat) == 1 and not any(isinstance(v, dict) for v in doc.values()):
            (path,) = flat
            return path, len(head.rstrip()), line[cut:].strip()
        return None
    return None


def _sections(lines: list[str]) -> list:
    """``[(table path, first line, end line)]``: the top-level keys (path ``()``) and each
    ``[header]``'s lines, in order."""
    out, start, path = [], 0, ()
    for i, line in enumerate(lines):
        h = _header_path(line)
        if h is not None:
            out.append((path, start, i))
            path, start = h, i
    out.append((path, start, len(lines)))
    return out


def _annotated(line: str, end: int, comment: str, value_text: str, note: str | None, key_text: str) -> str:
    """The key line with its value replaced; the comment kept and the note appended, at the
    comment's column where the new value leaves room."""
    indent = line[: len(line) - len(line.lstrip())]
    body = f"{indent}{key_text} = {value_text}"
    old = comment[1:].strip() if comment.startswith("#") else comment
    text = "; ".join(x for x in (old, note) if x)
    if not text:
        return body
    column = line.find(comment) if comment else len(body) + 2
    return body.ljust(max(column, len(body) + 2)) + "# " + text


def edited_in_place(source: str, values: Mapping, notes: Mapping | None = None, header: str = "",
                    replace: Mapping | None = None) -> str:
    """``source`` (TOML text) with the keys of ``values`` (``{key path tuple: value}``) set in the
    text itself: every other line -- comments, layout, the order of tables -- stays as written.

    A key written on a line of its own gets its new value on that line, its comment kept and the
    key's note of ``notes`` appended; a key the text lacks is added at the end of its table (a
    missing table is added after its parent's lines).  ``replace`` (``{table path: table}``)
    first swaps whole tables, their sub-tables included, for new ones written where the old ones
    began (another law's ``[controller]``).  ``header`` (comment lines) goes first.  The result is
    read back and must be the document with exactly these changes; where the text cannot be
    edited so (a key inside an inline table, a value over several lines), the document is written
    again by :func:`~designer.util.toml_write.dumps` (comments are then lost, and the header
    says so).

    Raises
    ------
    designer.errors.SpecError
        ``source`` is no valid TOML, or a value cannot be written as TOML.
    """
    notes = dict(notes or {})
    expected = parse_toml(source)
    lines = source.splitlines()
    for path, table in (replace or {}).items():
        _assign(expected, list(path), toml_value(".".join(path), table), ".".join(path))
        lines = _replace_table(lines, tuple(path), table)
    for path, value in values.items():
        _assign(expected, list(path), toml_value(".".join(path), value), ".".join(path))
    for path, value in values.items():
        lines = _set_line(lines, tuple(path), _literal(value), notes.get(tuple(path)))
    prefix = [f"# {line}".rstrip() for line in header.splitlines()]
    text = "\n".join(prefix + lines) + "\n"
    try:
        ok = tomllib.loads(text) == expected
    except tomllib.TOMLDecodeError:
        ok = False
    if ok:
        return text
    try:
        return dumps(expected, header=(header + "\n" if header else "") + "(re-written: the original layout could "
                                                                          "not be edited in place; comments dropped)")
    except (TypeError, ValueError) as exc:
        raise SpecError("spec", f"the changed spec cannot be written as TOML: {exc}") from None


def _set_line(lines: list[str], path: tuple, value_text: str, note: str | None) -> list[str]:
    """``lines`` with ``path`` set to ``value_text`` (see :func:`edited_in_place`); unchanged when
    the text does not hold the key in a form this editor writes (the caller's read-back notices)."""
    sections = _sections(lines)
    for table, start, end in sections:
        if table != path[: len(table)]:
            continue
        for i in range(start, end):
            found = _key_line(lines[i])
            if found is not None and table + found[0] == path:
                key_text = lines[i].split("=", 1)[0].strip()
                lines = list(lines)
                lines[i] = _annotated(lines[i], found[1], found[2], value_text, note, key_text)
                return lines
    key = path[-1]
    key_text = key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)
    new = f"{key_text} = {value_text}" + (f"  # {note}" if note else "")
    owner = [s for s in sections if s[0] == path[:-1]]
    lines = list(lines)
    if owner:
        _, start, end = owner[0]
        at = end
        while at > start + 1 and not lines[at - 1].strip():  # after the table's last line, before blanks
            at -= 1
        return lines[:at] + [new] + lines[at:]
    # a new table goes after the last table inside its parent (the top level: the end)
    parent = [s for s in sections if s[0][: len(path) - 2] == path[:-2]] if len(path) > 2 else []
    block = [f"[{'.'.join(path[:-1])}]", new]
    if parent:
        at = max(end for _, _, end in parent)
        while at > 0 and not lines[at - 1].strip():
            at -= 1
        return lines[:at] + block + lines[at:]
    return lines + [""] + block


def _replace_table(lines: list[str], path: tuple, table: dict) -> list[str]:
    """``lines`` without the sections of ``path`` and its sub-tables, ``table`` written where the
    first of them began (at the end when the text has none under a header)."""
    sections = _sections(lines)
    mine = [s for s in sections if s[0][: len(path)] == path and len(s[0]) >= len(path)]
    body = dumps({"_": table}).splitlines()  # "[_]", its keys, "[_.sub]", ...
    rendered = [line.replace("[_", "[" + ".".join(path), 1) if line.startswith("[_") else line for line in body]
    if not mine:
        return list(lines) + [""] + rendered
    keep = [line for i, line in enumerate(lines) if not any(start <= i < end for _, start, end in mine)]
    at = mine[0][1]  # no line before the first removed section is removed
    return keep[:at] + rendered + ([""] if at < len(keep) and keep[at].strip() else []) + keep[at:]
