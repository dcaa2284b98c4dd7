"""Strict JSON: every document the tool writes parses with any JSON reader (RFC 8259).

Python's :mod:`json` writes ``NaN``, ``Infinity`` and ``-Infinity`` unless told not to, and those
are not JSON: a run whose disturbance becomes undefined (``sqrt(2 - t)`` after t = 2) gave a
``metrics.json`` that JavaScript, jq or a strict parser refuse.  :func:`dumps` writes with
``allow_nan=False`` after :func:`sanitised` has replaced every non-finite number by ``null`` and
recorded why in the document's top-level :data:`NULL_REASONS` map: the JSON Pointer (RFC 6901)
of each such value -> its reason (``"NaN (not a number)"``, ``"+Infinity"``, ``"-Infinity"``,
or a reason the producer gives).  ``null`` values the producer wrote itself (a settling time of
a run that never settled) are its own and have no entry.  docs/contract.md, section 8.
"""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["dumps", "sanitised", "pointer", "NULL_REASONS"]

#: the top-level key of a document that maps each value made null to its reason
NULL_REASONS = "null_reasons"


def pointer(path) -> str:
    """The JSON Pointer of the key/index path ``path`` (``("laws", "pid", "l2")`` -> ``/laws/pid/l2``)."""
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in path)


def _reason(v: float) -> str:
    return "NaN (not a number)" if math.isnan(v) else ("+Infinity" if v > 0 else "-Infinity")


def sanitised(doc, reasons: dict | None = None):
    """``doc`` as plain JSON values: numpy scalars and arrays as Python numbers and lists, tuples as
    lists, every non-finite float as None; when ``doc`` is a dict and something was made None, its
    :data:`NULL_REASONS` maps the value's pointer to the reason -- ``reasons`` (pointer -> text)
    first, else the value it was.

    Raises
    ------
    TypeError
        A value JSON cannot hold (as :func:`json.dumps` would).
    """
    found: dict = {}
    given = dict(reasons or {})

    def walk(v, path):
        if isinstance(v, dict):
            return {(k.item() if isinstance(k, np.generic) else k): walk(x, (*path, k)) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [walk(x, (*path, i)) for i, x in enumerate(v)]
        if isinstance(v, np.ndarray):
            return walk(v.tolist(), path)
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        if isinstance(v, (int, np.integer)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            v = float(v)
            if math.isfinite(v):
                return v
            where = pointer(path)
            found[where] = given.get(where, _reason(v))
            return None
        if v is None or isinstance(v, str):
            return v
        raise TypeError(f"{type(v).__name__} at {pointer(path) or '/'} is not JSON")

    out = walk(doc, ())
    if found and isinstance(out, dict):
        out[NULL_REASONS] = {**out.get(NULL_REASONS, {}), **found}
    return out


def dumps(doc, *, indent: int | None = 2, reasons: dict | None = None, **kwargs) -> str:
    """``doc`` as strict JSON text (:func:`sanitised`, then ``json.dumps(..., allow_nan=False)``);
    ``kwargs`` go to :func:`json.dumps` (``ensure_ascii`` ...)."""
    return json.dumps(sanitised(doc, reasons), indent=indent, allow_nan=False, **kwargs)
