"""``law = "custom"``: the ``[controller.gains]``, ``[controller.states]``,
``[controller.signals]`` and ``[controller.lyapunov]`` tables, parsed into a
:class:`~designer.laws.custom.CustomDefinition`.

Names an expression may use: the inputs ``x, y, xd, xd_dot, xd_ddot, ude_enable`` (0 or 1), the
errors ``e1 = x - xd`` and ``e2 = y - xd_dot``, ``u`` (the applied command after saturation: for a
state that integrates what the plant received, anti-windup), ``pi``, the nominal plant
parameters, the gains, the states and the other signals; the function catalogue, plus
``sig(a, r)`` = sign(a)|a|^r (r a rational constant, 0 < r <= 10) and
``sat(a, lo, hi)``.  Signals may come in any order (they are sorted by dependency; a cycle is
refused); ``tau`` is required; ``sigma`` and ``w_hat`` become those outputs and every other
signal an extra output.  Every failure is a :class:`~designer.errors.SpecError` naming the key.
"""

from __future__ import annotations

import math
import re

import sympy as sp

from ..errors import SpecError
from ..laws.base import GAIN_MAX, GAIN_MIN
from ..laws.custom import CustomDefinition, gain_symbol
from ..symbolic import Clamp, Sig
from ..util.toml_table import Table
from .expressions import parse_expression, vocabulary
from .names import check_custom_name

__all__ = ["parse_custom", "CUSTOM_INPUTS", "LAW_FUNCTIONS", "MAX_CUSTOM_ITEMS", "MAX_SIG_DENOMINATOR",
           "MAX_INLINED_NODES"]  # fmt: skip

#: the names of the interface an expression of a custom law may read
CUSTOM_INPUTS = ("x", "y", "xd", "xd_dot", "xd_ddot", "ude_enable", "e1", "e2", "u")
#: at most this many gains, states and signals each (the generated struct stays small)
MAX_CUSTOM_ITEMS = 64
#: sig(a, r): r = m/n with n at most this (the lowering takes one root per signed base)
MAX_SIG_DENOMINATOR = 99
#: nodes of an expression with the signals it reads substituted (as the checks and the lowering
#: see it): signals reading signals (``s1 = "(s0 + 1)*(s0 + 2)"``, ``s2 = ...``) double it at each
#: level, and every pass over the law -- substitution, derivative, printing -- costs that much
MAX_INLINED_NODES = 2000
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _sig(args, fail):
    a, r = args
    if not r.is_number:
        fail(f"sig(a, r): r must be a constant, got {r}")
    try:
        q = sp.nsimplify(r, rational=True)
    except (TypeError, ValueError):
        fail(f"sig(a, r): r = {r} is not a rational constant")
    if not q.is_Rational or q.q > MAX_SIG_DENOMINATOR or not 0 < q <= 10:
        fail(f"sig(a, r): r must be a rational 0 < r <= 10 with a denominator of at most {MAX_SIG_DENOMINATOR}, "
             f"got {r}")  # fmt: skip
    return Sig(a, q)


def _sat(args, fail):
    a, lo, hi = args
    if lo.is_number and hi.is_number and not lo < hi:
        fail(f"sat(a, lo, hi): lo = {lo} must be less than hi = {hi}")
    return Clamp(a, lo, hi)


#: the law vocabulary beyond the function catalogue: name -> (arity, builder)
LAW_FUNCTIONS = vocabulary("a custom law's signals and state rates ([controller] law = \"custom\")",
                           {"sig": (2, _sig), "sat": (3, _sat)})  # fmt: skip


def _names_of(table: Table | None, what: str, taken: dict, plant_params) -> list[str]:
    if table is None:
        return []
    names = list(table.data)
    if len(names) > MAX_CUSTOM_ITEMS:
        raise SpecError(table.path, f"at most {MAX_CUSTOM_ITEMS} {what}, got {len(names)}")
    for n in names:
        key = table.key(n)
        if not _IDENT.match(n) or len(n) > 31:
            raise SpecError(key, "names must be identifiers [A-Za-z][A-Za-z0-9_]* of at most 31 characters")
        if n in taken:
            raise SpecError(key, f"{n!r} is already {taken[n]}")
        if n in plant_params:
            raise SpecError(key, f"{n!r} is a nominal plant parameter")
        check_custom_name(n, key, signal=what == "signals")
        taken[n] = f"a {what[:-1]} of this law"
    return names


def parse_custom(ctl: Table, plant) -> dict:
    """The gains of a custom law: ``{"definition": CustomDefinition, <gain>: value, ...}``."""
    gt = ctl.table("gains", required=False)
    st = ctl.table("states", required=False)
    sgt = ctl.table("signals")
    lt = ctl.table("lyapunov", required=False)
    taken = {n: "a name of the interface" for n in CUSTOM_INPUTS}
    gain_names = _names_of(gt, "gains", taken, plant.params)
    state_names = _names_of(st, "states", taken, plant.params)
    signal_names = _names_of(sgt, "signals", taken, plant.params)
    if "tau" not in signal_names:
        raise SpecError(sgt.path, "a custom law defines the virtual control: add tau = \"...\"")
    values = _gain_values(gt, gain_names)
    r = lambda n: sp.Symbol(n, real=True)  # noqa: E731
    names = {n: r(n) for n in CUSTOM_INPUTS}
    names.update(plant.symbols)
    names.pop("x", None), names.pop("y", None)  # the plant's x, y are the measurements: the same symbols
    names.update({"x": r("x"), "y": r("y")})
    names.update({n: gain_symbol(n, values[n]) for n in gain_names})
    names.update({n: r(n) for n in state_names + signal_names})

    def expr(table, name, key=None):
        return parse_expression(table.raw(name), key or table.key(name), names, LAW_FUNCTIONS)

    signals = [(n, expr(sgt, n)) for n in signal_names]
    texts = [(("signals", n), sgt.raw(n)) for n in signal_names]
    sgt.finish()
    _acyclic(signals, sgt)
    inlined = _inlined_sizes(signals, sgt)
    states = _state_definitions(st, state_names, names, inlined, texts)
    lyapunov = None
    if lt is not None:
        lyapunov = expr(lt, "V")
        texts.append((("lyapunov", "V"), lt.raw("V")))
        _bounded_inline(lyapunov, inlined, lt.key("V"))
        lt.finish()
    sign = lambda v: 1 if v > 0 else -1 if v < 0 else 0  # noqa: E731
    definition = CustomDefinition(tuple((n, sign(values[n])) for n in gain_names), tuple(states), tuple(signals),
                                  lyapunov, tuple(texts))  # fmt: skip
    return {"definition": definition, **values}


def _gain_values(gt: Table | None, gain_names: list[str]) -> dict:
    """``{gain: value}`` of ``[controller.gains]``, each 0 or within the gain range."""
    values = {}
    for n in gain_names:
        v = gt.number(n)
        if v != 0.0 and not GAIN_MIN <= abs(v) <= GAIN_MAX:
            raise SpecError(gt.key(n), f"must be 0 or satisfy {GAIN_MIN:g} <= |{n}| <= {GAIN_MAX:g}, got {v!r}")
        values[n] = v
    if gt is not None:
        gt.finish()
    return values


def _state_definitions(st: Table | None, state_names: list[str], names: dict, inlined: dict, texts: list) -> list:
    """``[(name, rate, init)]`` of ``[controller.states]``; each rate's text is appended to ``texts``."""
    states = []
    for n in state_names:
        raw = st.raw(n)
        if not isinstance(raw, dict):
            raise SpecError(st.key(n), 'a state is a table: { rate = "...", init = 0.0 }')
        e = Table(raw, st.key(n))
        rate = parse_expression(e.raw("rate"), e.key("rate"), names, LAW_FUNCTIONS)
        texts.append((("states", n, "rate"), e.raw("rate")))
        _bounded_inline(rate, inlined, e.key("rate"))
        init = e.number("init", 0.0)
        if not math.isfinite(init) or abs(init) > GAIN_MAX:
            raise SpecError(e.key("init"), f"must be a finite number of magnitude at most {GAIN_MAX:g}")
        e.finish()
        states.append((n, rate, float(init)))
    if st is not None:
        st.finish()
    return states


def _tree_size(expr, weights: dict) -> int:
    """Nodes of ``expr``'s tree with each symbol in ``weights`` counted as that many nodes (the
    signal it stands for, substituted): the size the substituted tree would have, without building
    it."""
    if expr in weights:
        return weights[expr]
    return 1 + sum(_tree_size(a, weights) for a in expr.args)


def _inlined_sizes(signals, table: Table) -> dict:
    """``{signal symbol: nodes of its expression with the signals it reads substituted}``, each at
    most :data:`MAX_INLINED_NODES` (the signals are acyclic: dependencies first)."""
    by_symbol = {sp.Symbol(n, real=True): (n, e) for n, e in signals}
    sizes = {}

    def size(sym):
        if sym not in sizes:
            n, e = by_symbol[sym]
            for dep in e.free_symbols & by_symbol.keys():
                size(dep)
            sizes[sym] = _bounded_inline(e, sizes, table.key(n))
        return sizes[sym]

    for sym in by_symbol:
        size(sym)
    return sizes


def _bounded_inline(expr, sizes: dict, key: str) -> int:
    n = _tree_size(expr, sizes)
    if n > MAX_INLINED_NODES:
        raise SpecError(key, f"with the signals it reads substituted this expression has {n} nodes; the limit is "
                             f"{MAX_INLINED_NODES} (signals that read signals multiply: use a state, or fewer levels)")  # fmt: skip
    return n


def _acyclic(signals, table: Table) -> None:
    """Refuse a cycle among the signals (``u`` reads ``tau``: the command is computed from it)."""
    by_name = dict(signals)
    syms = {sp.Symbol(n, real=True): n for n in by_name}

    def deps(n):
        free = by_name[n].free_symbols
        out = {syms[s] for s in free if s in syms}
        if sp.Symbol("u", real=True) in free:
            out.add("tau")
        return out

    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(deps(n)):
            if state.get(d) == 1:
                loop = stack[stack.index(d):] + [d]
                raise SpecError(table.key(n), f"the signals form a cycle: {' -> '.join(loop)} (an algebraic loop; "
                                "a state can break it)")  # fmt: skip
            if d not in state:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in by_name:
        if n not in state:
            visit(n)

