"""The names a spec may not give its own parameters, each with the reason it is taken.

Derived, not listed: the generated interface (:mod:`designer.symbolic.names`), the function
catalogue, the differentiator's definition, and every gain, signal and state the laws build
(:meth:`designer.laws.base.Law.internal_names`) -- a name a law introduces tomorrow is reserved
tomorrow.  Names of the shape the lowering makes up (``cse0``, ``pre1``, ``abs_e2``, ``zf0``,
``x_next`` ...) are refused by pattern.

So are the macros the generated C defines (:func:`macro_clash`), read from the ``#define`` s of the
C templates and the headers shipped with them -- a field ``params->PAPER_SIM_N_STATES`` would be
macro-expanded.  ``{{ NAME }}`` in a macro's name stands for *any* spec's name in capitals (two
controllers' headers may be included in one file), and the header's ``{{ NAME }}_{{ cname }}``
for the structural constants of every law (:meth:`designer.laws.base.Law.constant_names`) and
:data:`designer.symbolic.names.HEADER_CONSTANTS`.
"""

from __future__ import annotations

import re
from functools import lru_cache

from ..errors import SpecError
from ..laws import LAWS, differentiator
from ..symbolic import catalogue
from ..symbolic.c_library import why_reserved
from ..symbolic.names import (BASE_OUTPUTS, C_KEYWORDS, GENERATED_PATTERN, HEADER_CONSTANTS, INPUTS, LOG_COLUMNS,
                              PY_KEYWORDS, STEP_NAMES, WORLD_NAMES)  # fmt: skip
from ..util.templates import templates_dir

__all__ = ["reserved", "check_param_name", "check_custom_name", "LAW_SIGNALS", "template_macros", "macro_clash",
           "own_suffixes", "check_own_identifier"]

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


#: the C files of templates/: ``x.c.jinja``, ``x.h.jinja``, ``x.h`` and the extension-less
#: fragments the C templates include (``ieee_guard.jinja``) -- not the XML, Python or HTML ones
_C_FILE = re.compile(r"[^.]+(?:\.[ch])?(?:\.jinja)?\Z")
_PLACEHOLDER = re.compile(r"\{\{-?\s*(\w+)\s*-?\}\}")
#: a macro definition; the name may hold placeholders (``#define {{ NAME }}_H``)
_DEFINE = re.compile(r"^[ \t]*#[ \t]*define[ \t]+((?:\w|\{\{[^}]*\}\})+)", re.MULTILINE)
#: a template loop over the structural constants: its variables are the constants' names
_CONSTANTS_LOOP = re.compile(r"\{%-?\s*for\s+(\w+)\b[^%]*\bin\s+constants\s*-?%\}")
#: what {{ NAME }} is: a spec name (designer.spec.load.NAME_RE) in capitals -- any spec's
_ANY_NAME = "[A-Z][A-Z0-9_]*"


@lru_cache(maxsize=1)
def template_macros() -> tuple[tuple[str, str, frozenset], ...]:
    """``(macro, file, constant placeholders)`` of every ``#define`` in the C of templates/: the
    name as written (``{{ NAME }}_N_STATES``), the file relative to templates/, and the
    placeholders in it that stand for a structural constant's name."""
    root = templates_dir()
    out = {}
    for path in sorted(p for p in root.rglob("*") if p.is_file() and _C_FILE.match(p.name)):
        text = path.read_text(encoding="utf-8", errors="replace")
        loops = frozenset(_CONSTANTS_LOOP.findall(text))
        for m in _DEFINE.finditer(text):
            out.setdefault(m.group(1), (path.relative_to(root).as_posix(), loops))
    return tuple((macro, where, loops) for macro, (where, loops) in out.items())


@lru_cache(maxsize=1)
def _constant_names() -> tuple[str, ...]:
    """Every structural constant a header may define: every law's, and the header's own."""
    return tuple(sorted({n for law in LAWS.values() for n in law.constant_names()} | set(HEADER_CONSTANTS)))


def _macro_regex(macro: str, loops: frozenset, constants: tuple[str, ...] | None) -> str:
    """The names ``macro`` can expand to: ``{{ NAME }}`` any spec name in capitals, a constant's
    placeholder one of ``constants`` (None: any identifier -- the cheap first test), any other
    placeholder any identifier (a value the generator fills in that the spec cannot foresee)."""
    out, pos = [], 0
    for m in _PLACEHOLDER.finditer(macro):
        out.append(re.escape(macro[pos : m.start()]))
        var = m.group(1)
        if var == "NAME":
            out.append(_ANY_NAME)
        elif var in loops and constants is not None:
            out.append("(?:" + "|".join(map(re.escape, constants)) + ")")
        else:
            out.append(r"\w+")
        pos = m.end()
    out.append(re.escape(macro[pos:]))
    return "".join(out)


@lru_cache(maxsize=2)
def _macros(exact: bool) -> tuple[tuple[re.Pattern, str, str, frozenset], ...]:
    constants = _constant_names() if exact else None
    return tuple((re.compile(_macro_regex(m, loops, constants) + r"\Z"), m, where, loops)
                 for m, where, loops in template_macros())  # fmt: skip


def macro_clash(name: str) -> str | None:
    """What macro of the generated C ``name`` would be (``"<NAME>_P of templates/c/header.h.jinja"``),
    or None.  A first test with every constant placeholder open keeps the common case from
    building the laws (their constants are known only by building them)."""
    if not any(rx.match(name) for rx, _, _, _ in _macros(False)):
        return None
    for rx, macro, where, loops in _macros(True):
        if rx.match(name):
            # the constant it is, by name: <NAME>_P rather than <NAME>_<cname>
            const = next((c for c in _constant_names() if re.match(_macro_regex(macro, loops, (c,)) + r"\Z", name)), "")
            shown = _PLACEHOLDER.sub(lambda m, c=const: "<NAME>" if m.group(1) == "NAME" else c or f"<{m.group(1)}>",
                                     macro)  # fmt: skip
            return f"{shown} of templates/{where}"
    return None


def check_param_name(name: str, key: str, laws: tuple[str, ...]) -> None:
    """Refuse a parameter name the generated code or a law already uses (one line naming the key,
    and what to do)."""
    if name in C_KEYWORDS or name in PY_KEYWORDS:
        raise SpecError(key, f"{name!r} is a C or Python keyword")
    clash = why_reserved(name)
    if clash is not None:  # a field params->NULL would be macro-expanded: the C breaks
        raise SpecError(key, f"{name!r} is {clash}: the generated C would not compile or would change; rename "
                             f"the parameter (e.g. {name}_p)")  # fmt: skip
    macro = macro_clash(name)
    if macro is not None:  # params->NAME would be macro-expanded: the C breaks or silently changes
        raise SpecError(key, f"{name!r} is a macro the generated C defines ({macro}; <NAME> is any spec's name in "
                             f"capitals: two controllers' headers may meet in one file); rename the parameter "
                             f"(e.g. {name.lower()})")  # fmt: skip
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


#: an identifier the C templates put in the design's own namespace: ``{{ name }}_step``,
#: ``{{ name }}_sig``, ``{{ name }}_isr_ctx_t`` ... (the group: what follows ``<name>_``)
_OWN_IDENTIFIER = re.compile(r"\{\{-?\s*name\s*-?\}\}_(\w+)")


@lru_cache(maxsize=1)
def own_suffixes() -> frozenset:
    """Every ``s`` of an identifier ``<name>_s`` the C templates declare -- the functions, types and
    static helpers of the generated C (``step``, ``params_t``, ``sig``, ``clamp`` ...), read from the
    templates, so a helper added tomorrow is here tomorrow."""
    root = templates_dir()
    out = set()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and _C_FILE.match(p.name)):
        out |= set(_OWN_IDENTIFIER.findall(path.read_text(encoding="utf-8", errors="replace")))
    return frozenset(out)


def check_own_identifier(name: str, key: str, spec_name: str) -> None:
    """Refuse a custom signal named like one of the generated C's own identifiers of the spec
    ``spec_name`` (``<spec_name>_sig`` ...): a signal is a local of ``<spec_name>_step`` and would
    hide the helper the step calls after it."""
    head = f"{spec_name}_"
    if name.startswith(head) and name[len(head):] in own_suffixes():
        raise SpecError(key, f"{name!r} is an identifier of the generated {spec_name}.c (a function, type or "
                             f"helper): as a local of {spec_name}_step it would hide it; rename the signal")  # fmt: skip
