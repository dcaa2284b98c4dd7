"""[units]: the physical units of the design's quantities, for labels, the report, the header and
the FMU.

A unit is a label, never arithmetic: the equations are the spec's, in whatever consistent units
its numbers are written.  Without ``[units]`` nothing is labelled with a unit (never a guessed
"m").  Keys: ``x`` (position; y is x/time, w is x/time^2), ``u`` (the control), ``time`` (default
"s"), and any plant parameter or gain by name.

Every unit must be one the units library (pint) knows, so that a label is a unit and not a typo;
``time`` must be a time and, since Ts and every time of a spec are seconds by the contract, the
second itself -- a "ms" label would mislabel every number the spec gives in seconds.  The loop's
other signals take their units from x's, u's and time's (:func:`derived_units`: the velocity, the
acceleration-level signals tau, u_eq, u_n, w, w_hat, the time constants), for the header, the
FMU, the figures and ``metrics.json``.
"""

from __future__ import annotations

import re
from functools import lru_cache

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = ["parse_units", "UNIT_RE", "QUANTITIES", "DERIVED", "derived_units", "gain_unit", "grouped"]

#: each signal or parameter of the loop whose unit follows from [units]: (the quantity it is in,
#: the power of time it is divided by) -- e2 = x' is x/time, e2' = tau + w is x/time^2
DERIVED = {
    "x": ("x", 0), "xd": ("x", 0), "e1": ("x", 0), "x_meas": ("x", 0),
    "y": ("x", 1), "xd_dot": ("x", 1), "e2": ("x", 1), "y_hat": ("x", 1),
    "xd_ddot": ("x", 2), "w": ("x", 2), "w_hat": ("x", 2), "u_n": ("x", 2), "u_eq": ("x", 2), "tau": ("x", 2),
    "acc": ("x", 2),
    "u": ("u", 0), "u_raw": ("u", 0), "u_min": ("u", 0), "u_max": ("u", 0), "u_last": ("u", 0),
    "Ts": ("time", 0), "time": ("time", 0), "t": ("time", 0),
}  # fmt: skip


@lru_cache(maxsize=1)
def _registry():
    import pint  # only a spec with [units] pays for its import

    return pint.UnitRegistry()


def _quantity(value: str, key: str):
    """``value`` as pint's unit; the key's error when pint knows no such unit."""
    try:
        return _registry().parse_units(value.replace("·", "*").replace("^", "**"))
    except Exception:  # noqa: BLE001 -- pint raises several kinds (undefined unit, syntax); all one answer
        raise SpecError(key, f"{value!r} is not a unit the units library (pint) knows; e.g. \"m\", \"rad\", "
                             "\"N*m\", \"m/s^2\", \"kg*m^2\"") from None  # fmt: skip


def _check_time(value: str, key: str) -> None:
    unit = _quantity(value, key)
    if unit.dimensionality != _registry().second.dimensionality:
        raise SpecError(key, f"must be a time, got {value!r} ({unit.dimensionality})")
    if unit != _registry().second:
        raise SpecError(key, f"every time of a spec is in seconds (sample_time, T, the durations: the contract), "
                             f"so the time unit is \"s\"; got {value!r}, which would label those numbers wrongly")  # fmt: skip


def grouped(unit: str) -> str:
    """``unit`` as a factor of a compound label: a product or quotient in parentheses (``(N*m)``),
    a plain unit as it is (``m``)."""
    return f"({unit})" if any(c in unit for c in "/* ·") else unit


def _divided(unit: str, power: int, time: str = "s") -> str:
    """``unit`` per ``time`` to ``power`` as a label: ``m/s``, ``rad/s^2``, ``(N*m)/s``."""
    if power == 0:
        return unit
    return f"{grouped(unit)}/{time}" + (f"^{power}" if power > 1 else "")


def derived_units(units: dict) -> dict[str, str]:
    """The unit of every name of :data:`DERIVED` that ``units`` (a parsed ``[units]``) sets, with
    the spec's own entries on top; empty without ``[units]`` (no unit is ever guessed)."""
    if not units:
        return {}
    base = {"time": "s", **units}
    out = {name: _divided(base[q], p, base["time"]) for name, (q, p) in DERIVED.items() if q in base}
    return {**out, **units}


def gain_unit(template: str, units: dict) -> str | None:
    """A law's gain unit (``"[x]/s^2"``, ``"1/s"``, ``"s"``, ``"1"``) in the spec's units: ``[x]``
    and ``[u]`` replaced by the labels of ``units`` (a parsed ``[units]``); None when it names a
    quantity ``units`` does not set, or without ``[units]`` at all (no unit is ever guessed)."""
    if not units:
        return None
    out = template
    for quantity in ("x", "u"):
        if f"[{quantity}]" in out:
            if quantity not in units:
                return None
            out = out.replace(f"[{quantity}]", grouped(units[quantity]))
    return out


#: the quantities every design has, besides its parameters and gains
QUANTITIES = ("x", "u", "time")
#: a unit string: SI-like symbols, products, quotients, powers, a few signs (at most 32 characters)
UNIT_RE = re.compile(r"^[A-Za-z0-9%°µΩ·/*^()._ \-]{1,32}$")


def parse_units(t: Table | None, names) -> dict[str, str]:
    """``[units]`` as a dict (name -> unit); ``names``: the parameters and gains a unit may be
    given for, besides :data:`QUANTITIES`."""
    if t is None:
        return {}
    allowed = set(QUANTITIES) | set(names)
    out = {}
    for name in list(t.data):
        key = t.key(name)
        if name not in allowed:
            raise SpecError(key, f"not a quantity of this design (x, u, time, or a parameter or gain: "
                                 f"{', '.join(sorted(set(names))) or 'none'})")  # fmt: skip
        value = t.raw(name)
        # the unit lands in the header's comments: nothing that could end or open one
        if (not isinstance(value, str) or not UNIT_RE.match(value) or not value.strip()
                or any(seq in value for seq in ("/*", "*/", "//"))):
            raise SpecError(key, "a unit is a short string such as \"m\", \"N\", \"rad/s\" or \"kg*m^2\" "
                                 "(letters, digits, % ° µ Ω · / * ^ ( ) . _ - and spaces, at most 32 characters; no /*, */ or //)")
        _check_time(value.strip(), key) if name == "time" else _quantity(value.strip(), key)
        out[name] = value.strip()
    t.finish()
    return out
