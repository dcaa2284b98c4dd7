"""The names a spec may not give its own parameters, each with the reason it is taken.

Derived, not listed: the generated interface (:mod:`designer.symbolic.names`), the function
catalogue, the differentiator's definition, and every gain, signal and state the laws build
(:meth:`designer.laws.base.Law.internal_names`) -- a name a law introduces tomorrow is reserved
tomorrow.  Names of the shape the lowering makes up (``cse0``, ``pre1``, ``abs_e2``, ``zf0``,
``x_next`` ...) are refused by pattern.
"""

from __future__ import annotations

from functools import lru_cache

from ..errors import SpecError
from ..laws import LAWS, differentiator
from ..symbolic import catalogue
from ..symbolic.c_library import why_reserved
from ..symbolic.names import (BASE_OUTPUTS, C_KEYWORDS, GENERATED_PATTERN, INPUTS, LOG_COLUMNS, PY_KEYWORDS, STEP_NAMES,
                              WORLD_NAMES)

__all__ = ["reserved", "check_param_name", "check_custom_name", "LAW_SIGNALS"]

#: names of the generated code that a custom law's signals may define (they are law signals in the
#: built-in laws: sigma and w_hat become those outputs, tau is the virtual control)
LAW_SIGNALS = ("tau", "sigma", "w_hat", "u_eq", "u_n", "v")


@lru_cache(maxsize=None)
def reserved(laws: tuple[str, ...]) -> dict:
    """``{name: why it is taken}`` for a spec whose generated code may build ``laws``."""
    taken = {}
    for n in catalogue.names():
        taken[n] = "the name of a math function or constant"
    for n in sorted(differentiator.names()):
        taken[n] = "a name of the [differentiator]"
    for n in WORLD_NAMES:
        taken[n] = "a parameter of the simulated world"
    for n in STEP_NAMES:
        taken[n] = "reserved for a signal of the generated code"
    for n in BASE_OUTPUTS:
        taken[n] = "reserved for a signal of the generated code (an output)"
    for n, _, _ in INPUTS:
        taken[n] = "reserved for a signal of the generated code (an input)"
    for key in laws:
        for n in sorted(LAWS[key].internal_names()):
            taken.setdefault(n, f"a gain, signal or state of the {key} law")
    return taken


def check_param_name(name: str, key: str, laws: tuple[str, ...]) -> None:
    """Refuse a parameter name the generated code or a law already uses (one line naming the key,
    and what to do)."""
    if name in C_KEYWORDS or name in PY_KEYWORDS:
        raise SpecError(key, f"{name!r} is a C or Python keyword")
    clash = why_reserved(name)
    if clash is not None:  # a field params->NULL would be macro-expanded: the C breaks
        raise SpecError(key, f"{name!r} is {clash}: the generated C would not compile or would change; rename "
                             f"the parameter (e.g. {name}_p)")  # fmt: skip
    why = reserved(laws).get(name)
    if why is not None:
        raise SpecError(key, f"{name!r} is {why}; rename the parameter (e.g. {name}_p)")
    if GENERATED_PATTERN.match(name):
        raise SpecError(key, f"{name!r} has the form of a name the generated code makes up (cse0, pre0, abs_*, "
                             f"pow_*, *_next, zf0 ...); rename the parameter")  # fmt: skip


def check_custom_name(name: str, key: str, signal: bool = False) -> None:
    """Refuse a gain, state or signal name of a custom law that the generated interface, the
    simulated log or the function catalogue already uses; a signal may be one of
    :data:`LAW_SIGNALS`.  (The other laws' names are free: a custom law is built alone.)"""
    if signal and name in LAW_SIGNALS:
        return
    if name in LOG_COLUMNS:
        raise SpecError(key, f"{name!r} is a column of the simulated log; rename it")
    check_param_name(name, key, ())
