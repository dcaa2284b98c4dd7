"""Writing a TOML document: the inverse of :func:`tomllib.loads` on what a spec holds.

A spec changed from Python (:meth:`designer.Design.with_params`) is written back to TOML text
and read again through the one spec reader, so that its generated files and manifest quote the
text the design came from.  :func:`dumps` writes tables after the plain keys of their parent,
nested tables under dotted headers and tables inside arrays inline; every float is written with
``repr`` (the shortest text that reads back to the same double).  :func:`dumps` reads its own
output back and refuses a document it cannot reproduce exactly.
"""

from __future__ import annotations

import json
import math
import re
import tomllib

__all__ = ["dumps"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+\Z")


def _key(k: str) -> str:
    if not isinstance(k, str):
        raise TypeError(f"a TOML key is a string, got {type(k).__name__}")
    return k if _BARE_KEY.match(k) else json.dumps(k, ensure_ascii=False)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON's escapes are TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write a {type(v).__name__} as a TOML value")


def _table(doc: dict, path: list[str], out: list[str]) -> None:
    for k, v in doc.items():
        if not isinstance(v, dict):
            out.append(f"{_key(k)} = {_value(v)}")
    for k, v in doc.items():
        if isinstance(v, dict):
            sub = path + [_key(k)]
            out.append("")
            out.append(f"[{'.'.join(sub)}]")
            _table(v, sub, out)


def dumps(doc: dict, header: str = "") -> str:
    """The TOML text of ``doc``.

    Parameters
    ----------
    doc : dict
        A document as :func:`tomllib.loads` returns it (tables, strings, integers, floats,
        booleans and arrays of them; no dates).
    header : str, optional
        Comment lines written first (each prefixed with ``# ``).

    Returns
    -------
    str
        Text that :func:`tomllib.loads` reads back to a document equal to ``doc``.

    Raises
    ------
    TypeError
        ``doc`` holds a value TOML cannot express.
    ValueError
        The text does not read back to ``doc`` (a NaN is compared as NaN).
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    body: list[str] = []
    _table(doc, [], body)
    text = "\n".join(lines + body).strip("\n") + "\n"
    if _canon(tomllib.loads(text)) != _canon(doc):
        raise ValueError("the TOML text does not read back to the document")
    return text


def _canon(v):
    """``v`` with NaN made comparable and tuples made lists."""
    if isinstance(v, dict):
        return {k: _canon(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_canon(x) for x in v]
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, bool):
        return ("bool", v)
    return v
