"""Typed, key-tracking access to one TOML table of a spec.

Every accessor names the dotted key in its error, and :meth:`Table.finish` rejects any key the
reader did not ask for, so a misspelt key is an error rather than a silently ignored setting.
"""

from __future__ import annotations

import difflib
import math
import sys

from ..errors import SpecError

__all__ = ["Table", "check_number", "shown", "SHOWN_DIGITS"]

_MISSING = object()
#: an integer with more digits than this is shown by its size, not its digits (a message is one line)
SHOWN_DIGITS = 20


def shown(v) -> str:
    """``repr(v)``, but a huge integer as ``an integer of about 1e400`` (TOML integers are unbounded;
    ``str`` of one beyond 4300 digits would even raise)."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**SHOWN_DIGITS:
        exponent = math.floor(math.log10(abs(v)))  # log10 takes any int; floor: "about" (10**k - 1 shows as 1ek)
        return f"an integer of about {'-' if v < 0 else ''}1e{exponent}"
    return repr(v)


def _typename(v):
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "array", dict: "table"}.get(
        type(v), type(v).__name__
    )


class Table:
    """A view on one TOML table at dotted ``path``.

    ``span``: ``(lo, hi)`` -- every number read through this table and the tables below it must be
    0 or of magnitude within [lo, hi] (a float32 spec: float's finite normal range)."""

    def __init__(self, data, path: str, span: tuple[float, float] | None = None):
        if not isinstance(data, dict):
            raise SpecError(path or "spec", f"must be a table, got {_typename(data)}")
        self.data = data
        self.path = path
        self.span = span
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted key of ``name`` in this table (what an error names)."""
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        """Whether the table states ``name`` (not marking it read)."""
        return name in self.data

    def raw(self, name, default=_MISSING):
        """The value of ``name`` as TOML gave it (``default`` when absent; without one, absent is an
        error), marked read."""
        self.used.add(name)
        if name not in self.data:
            if default is _MISSING:
                typo = self._typo_of(name)
                if typo is not None:  # the unknown key is the error to fix, the missing one its symptom
                    err = SpecError(self.key(typo), f"unknown key; did you mean {name!r}? "
                                                    f"({self.key(name)} is required and missing)")  # fmt: skip
                    err.covers = (self.key(name),)
                    raise err
                raise SpecError(self.key(name), "required key is missing")
            return default
        return self.data[name]

    def _typo_of(self, name: str) -> str | None:
        """The key of this table not read yet that most likely misspells ``name`` (case-insensitive
        difflib ratio above 0.65 -- ``rh0`` for ``rho``, not ``u_max`` for ``u_min`` (0.6); a one- or
        two-letter name only by case: ``t`` for ``T``), or None."""
        unread = {k.lower(): k for k in self.data if isinstance(k, str) and k not in self.used}
        if len(name) <= 2:
            return unread.get(name.lower())
        close = difflib.get_close_matches(name.lower(), list(unread), n=1, cutoff=0.65)
        return unread[close[0]] if close else None

    def number(self, name, default=_MISSING, *, gt=None, ge=None, lt=None, le=None) -> float:
        """``name`` as a finite float within the bounds (:func:`check_number`)."""
        v = self.raw(name, default)
        return check_number(v, self.key(name), gt=gt, ge=ge, lt=lt, le=le, span=self.span)

    def integer(self, name, default=_MISSING, *, ge=None, le=None) -> int:
        """``name`` as an integer (not a boolean, not a float) within the bounds."""
        v = self.raw(name, default)
        k = self.key(name)
        if isinstance(v, bool) or not isinstance(v, int):
            raise SpecError(k, f"must be an integer, got {_typename(v)} {shown(v)}")
        if ge is not None and v < ge:
            raise SpecError(k, f"must be >= {ge}, got {shown(v)}")
        if le is not None and v > le:
            raise SpecError(k, f"must be <= {le}, got {shown(v)}")
        return v

    def string(self, name, default=_MISSING, *, choices=None) -> str:
        """``name`` as a string, one of ``choices`` when given."""
        v = self.raw(name, default)
        k = self.key(name)
        if not isinstance(v, str):
            raise SpecError(k, f"must be a string, got {_typename(v)}")
        if choices is not None and v not in choices:
            raise SpecError(k, f"must be one of {', '.join(choices)}; got {v!r}")
        return v

    def table(self, name, required=True) -> "Table | None":
        """The sub-table ``name`` as a :class:`Table` (None when absent and not ``required``)."""
        if name not in self.data and not required:
            self.used.add(name)
            return None
        return Table(self.raw(name), self.key(name), self.span)

    def array(self, name, default=_MISSING) -> list:
        """``name`` as a list (its items are the caller's to check)."""
        v = self.raw(name, default)
        if not isinstance(v, list):
            raise SpecError(self.key(name), f"must be an array, got {_typename(v)}")
        return v

    def finish(self):
        """Reject keys nobody asked for."""
        for name in self.data:
            if name not in self.used:
                known = ", ".join(sorted(self.used)) or "none"
                raise SpecError(self.key(name), f"unknown key (known keys here: {known})")


def check_number(v, key, *, gt=None, ge=None, lt=None, le=None, span=None) -> float:
    """A finite real TOML number (integer or float, not boolean) within the given bounds (and, with
    ``span = (lo, hi)``, 0 or of magnitude within [lo, hi]).

    Every number of a spec is read here (:meth:`Table.number` and the readers of arrays and
    inline tables), so this is where a TOML integer beyond a double's range -- TOML's integers
    are unbounded, ``float()`` of one raises ``OverflowError`` -- becomes the key's error."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(key, f"must be a number, got {_typename(v)} {shown(v)}")
    try:
        v = float(v)
    except OverflowError:
        raise SpecError(key, f"must be a finite number within a double's range (|v| <= {sys.float_info.max:.4g}), "
                             f"got {shown(v)}") from None  # fmt: skip
    if not math.isfinite(v):
        raise SpecError(key, f"must be a finite number, got {v}")
    if gt is not None and not v > gt:
        raise SpecError(key, f"must be > {gt}, got {v!r}")
    if ge is not None and not v >= ge:
        raise SpecError(key, f"must be >= {ge}, got {v!r}")
    if lt is not None and not v < lt:
        raise SpecError(key, f"must be < {lt}, got {v!r}")
    if le is not None and not v <= le:
        raise SpecError(key, f"must be <= {le}, got {v!r}")
    if span is not None and v != 0 and not span[0] <= abs(v) <= span[1]:
        raise SpecError(key, f"must be 0 or within {span[0]:.8g} <= |v| <= {span[1]:.8g}, the finite normal range of "
                             f"float (precision = \"float32\"), got {v!r}")  # fmt: skip
    return v
