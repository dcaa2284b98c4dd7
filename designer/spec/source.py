"""A spec's bytes and its TOML document: read bounded, decoded with the offending key named.

A spec is read from a regular file (or standard input, ``-``), at most :data:`MAX_SPEC_BYTES`
plus one byte: a device such as ``/dev/zero``, a FIFO (which would block until a writer comes)
or a directory is refused before a byte is read -- the file is opened non-blocking and checked
with ``fstat`` on the open descriptor, so nothing can be swapped in between.  TOML's own errors
name a line and a column; a key given twice is reported by its dotted name instead.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tomllib

from ..errors import NO_SUCH_FILE, SpecError, SpecFileError

__all__ = ["MAX_SPEC_BYTES", "STDIN", "read_spec_bytes", "parse_toml"]

MAX_SPEC_BYTES = 256 * 1024
#: the path that means standard input
STDIN = "-"

_AT = re.compile(r"\(at line (\d+), column (\d+)\)")
_HEADER = re.compile(r"\s*\[\[?\s*(.+?)\s*\]\]?\s*(?:#.*)?\Z")


def _too_large(limit: int) -> SpecError:
    return SpecError("spec", f"file is larger than {limit} bytes, the limit")


def read_spec_bytes(path, limit: int = MAX_SPEC_BYTES) -> bytes:
    """The bytes of the spec at ``path`` (``"-"``: standard input), at most ``limit``.

    Raises
    ------
    SpecError
        ``spec``: missing, unreadable, not a regular file, or larger than ``limit``.
    """
    if str(path) == STDIN:
        data = sys.stdin.buffer.read(limit + 1)
        if len(data) > limit:
            raise _too_large(limit)
        return data
    name = str(path)
    try:
        # O_NONBLOCK: opening a FIFO without a writer returns at once instead of waiting forever
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise SpecFileError(name, NO_SUCH_FILE) from None
    except OSError as exc:
        raise SpecFileError(name, exc.strerror or str(exc)) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            what = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                    else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file")  # fmt: skip
            raise SpecFileError(name, f"it is {what}; a spec is a regular file (or - for stdin)")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, limit + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise SpecFileError(name, exc.strerror or str(exc)) from None
    finally:
        os.close(fd)
    if size > limit:
        raise _too_large(limit)
    return b"".join(chunks)


def _key_path(fragment: str) -> list[str] | None:
    """The dotted key a TOML key fragment (``a."b c"``) names, parsed by TOML itself."""
    try:
        doc = tomllib.loads(f"{fragment} = 0")
    except tomllib.TOMLDecodeError:
        return None
    path = []
    while isinstance(doc, dict) and len(doc) == 1:
        (k, doc), = doc.items()
        path.append(k)
    return path or None


_TOKEN = re.compile(r'\s+|"(?:[^"\\]|\\.)*"|\'[^\']*\'|[A-Za-z0-9_+:-]+|.')


def _unquote(token: str) -> str:
    if token[:1] == '"':
        return _key_path(token)[0] if _key_path(token) else token.strip('"')
    return token[1:-1] if token[:1] == "'" else token


def _frame(path: list, array: bool = False) -> dict:
    """An open inline table under ``path``, awaiting a key -- or, ``array``, an open array there,
    holding values."""
    return {"path": path, "key": [], "value": array, "array": array}


def _opens(frames: list, token: str, path: list) -> bool:
    """Whether ``token`` opens an inline table (``{``) or an array (``[``) under ``path``, pushed
    onto ``frames``."""
    if token not in ("{", "["):
        return False
    frames.append(_frame(path, array=token == "["))
    return True


def _array_token(frames: list, token: str, last):
    """A token inside an array: only the tables and arrays it opens or closes matter."""
    if not _opens(frames, token, frames[-1]["path"]) and token == "]" and len(frames) > 1:
        frames.pop()
    return last


def _key_token(frames: list, token: str, last):
    """A token where a key is expected: a part of the key, ``=`` (the key is assigned: the new
    ``last``) or ``}``."""
    top = frames[-1]
    if token == "=":
        last = top["path"] + top["key"]
        top["value"], top["key"] = True, []
    elif token == "}" and len(frames) > 1:
        frames.pop()
    elif token != ".":
        top["key"].append(_unquote(token))
    return last


def _value_token(frames: list, token: str, last):
    """A token in a value: a table or array opened under the key just assigned, ``,`` (the next
    key follows) or ``}``."""
    if _opens(frames, token, last or []):
        return last
    if token == ",":
        frames[-1]["value"] = False
    elif token == "}" and len(frames) > 1:
        frames.pop()
    return last


def _inline_key(line: str, column: int) -> list[str] | None:
    """The dotted key last assigned before ``column`` (1-based) of ``line``, through the inline
    tables open there: ``a = { b = { c = 1, c = 2 } }`` at the second value gives a.b.c."""
    frames = [_frame([])]
    last = None
    for token in _TOKEN.findall(line[: max(column - 1, 0)]):
        if token == "#":
            break
        if token.isspace():
            continue
        top = frames[-1]
        step = _array_token if top["array"] else _value_token if top["value"] else _key_token
        last = step(frames, token, last)
    return last


def _duplicate(text: str, message: str) -> tuple[str, int, str] | None:
    """``(dotted key, line, how it was found)`` of the key or table TOML refused as given twice,
    when it can tell."""
    at = _AT.search(message)
    if at is None:
        return None
    line_no = int(at.group(1))
    lines = text.splitlines()
    column = int(at.group(2))
    if 1 <= line_no <= len(lines) and "{" in lines[line_no - 1][: column - 1]:
        # inside an inline table: the key last assigned there, with the tables it sits in
        path = _inline_key(lines[line_no - 1], column)
        return (".".join(_table_of(lines, line_no) + path), line_no, "inline") if path else None
    declared = re.match(r"Cannot (?:declare|mutate immutable namespace|redefine namespace) \((.*?)\)", message)
    if declared and message.startswith("Cannot declare"):
        parts = [p.strip().strip("'\"") for p in declared.group(1).split(",") if p.strip()]
        return ".".join(parts), line_no, "declared"
    if not 1 <= line_no <= len(lines):
        return None
    line = lines[line_no - 1]
    header = _HEADER.match(line)
    if header:
        path = _key_path(header.group(1))
        return (".".join(path), line_no, "header") if path else None
    if "=" not in line:
        return None
    path = _key_path(line.split("=", 1)[0].strip())
    if path is None:
        return None
    return ".".join(_table_of(lines, line_no) + path), line_no, "key"


def _table_of(lines: list[str], line_no: int) -> list[str]:
    """The dotted name of the table line ``line_no`` belongs to (the last header above it)."""
    for previous in reversed(lines[: line_no - 1]):
        h = _HEADER.match(previous)
        if h:
            return _key_path(h.group(1)) or []
    return []


def parse_toml(text: str) -> dict:
    """The TOML document of ``text``; a key given twice names the key, any other error is
    ``spec: not valid TOML: ...``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        dup = _duplicate(text, msg) if msg.startswith(("Cannot", "Duplicate inline table key")) else None
        if dup is not None:
            key, line, how = dup
            if msg.startswith("Cannot mutate") and how != "inline":
                raise SpecError(key, f"not valid TOML: adds to an inline table or array defined before (line {line}), "
                                     "which TOML forbids") from None  # fmt: skip
            raise SpecError(key, f"not valid TOML: given twice (again at line {line}); each key and table may appear "
                                 "once") from None  # fmt: skip
        raise SpecError("spec", f"not valid TOML: {msg}") from None
    except (RecursionError, ValueError) as exc:
        raise SpecError("spec", f"not valid TOML: {type(exc).__name__}") from None
