"""[units]: the physical units of the design's quantities, for labels, the report, the header and
the FMU.

A unit is a label, never arithmetic: the equations are the spec's, in whatever consistent units
its numbers are written.  Without ``[units]`` nothing is labelled with a unit (never a guessed
"m").  Keys: ``x`` (position; y is x/time, w is x/time^2), ``u`` (the control), ``time`` (default
"s"), and any plant parameter or gain by name.
"""

from __future__ import annotations

import re

from ..errors import SpecError
from ..util.toml_table import Table

__all__ = ["parse_units", "UNIT_RE", "QUANTITIES"]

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
        out[name] = value.strip()
    t.finish()
    return out
