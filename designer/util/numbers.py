"""Numbers as the tool's tables and messages print them: one rule for the values that are no number.

Every text the tool writes -- a check's message, a summary table, the report -- formats a figure
through :func:`number`: a measured value with a format spec (``".4g"`` by default), ``None`` (not
measured, not applicable) as the caller's word for it, and the non-finite values as what they
are: ``inf`` and ``-inf`` with their sign, ``nan`` as ``nan`` -- never a NaN printed as
``inf``, or a negative infinity as a positive one.
"""

from __future__ import annotations

import math

__all__ = ["number"]


def number(x, spec: str = ".4g", missing: str = "-") -> str:
    """``x`` formatted with ``spec``; ``None`` as ``missing``; ``inf``, ``-inf`` and ``nan`` spelled
    out (a format spec would too, but ``"%"``-style and integer specs would raise on them)."""
    if x is None:
        return missing
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return format(x, spec)
