"""Numbers written as bounds: rounded outward, so that the text never states a bound the value breaks.

``f"|e1| < {v:.2g}"`` is false for v = 1.04e-5 (it prints 1e-05) and impossible for v = 0
(``|e1| < 0``).  :func:`at_most` rounds up and :func:`at_least` rounds down to the stated
significant digits, exactly (decimal arithmetic on the double's exact value), and the text uses
``<=`` / ``>=``: the printed number, read back as a float, bounds the value.
"""

from __future__ import annotations

import math
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal

__all__ = ["at_most", "at_least"]


def _rounded(v: float, digits: int, rounding) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    up = rounding == ROUND_CEILING
    text = f"{v:.{digits}g}"
    if (float(text) >= v) if up else (float(text) <= v):  # the ordinary rendering already bounds it
        return text
    d = Decimal(v)  # the double's exact value
    q = d.quantize(Decimal(1).scaleb(d.adjusted() - digits + 1), rounding=rounding)
    # q bounds v exactly and has at most ``digits`` significant digits, so the double nearest to
    # q -- what the text reads back as -- still bounds the double v
    return f"{float(q):.{digits}g}"


def at_most(v: float, digits: int = 2) -> str:
    """``v`` rounded up to ``digits`` significant digits: ``float(at_most(v)) >= v`` for every
    finite ``v`` (``"inf"``/``"nan"`` otherwise)."""
    return _rounded(float(v), digits, ROUND_CEILING)


def at_least(v: float, digits: int = 2) -> str:
    """``v`` rounded down to ``digits`` significant digits: ``float(at_least(v)) <= v``."""
    return _rounded(float(v), digits, ROUND_FLOOR)
