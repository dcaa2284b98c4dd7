"""The lowering of a step: the symbolic model becomes one discrete-time step, a :class:`~designer.ir.StepIR`.

The step follows CONTRACT section 3's timing: at sample k every output is a function of the
state at k and the inputs at k; then each state advances by one forward-Euler step,
``z[k+1] = z[k] + Ts * rate(k)`` (states that are already discrete take their ``next``).
The result is a flat, ordered list of assignments -- named signals in the paper's symbols,
common sub-expressions shared as ``cse<i>`` temporaries, and the next states -- over four
kinds of names: inputs, params, states and locals.
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from ..ir import Assign, Constant, Derived, Guard, InputField, ParamField, StateField, StepIR, Update
from ..model import Model, discrete_system
from ..symbolic import Cbrt, Positive, Select, Sig

__all__ = ["lower", "lower_system"]


def lower(model: Model) -> StepIR:
    """The controller model as one discrete step (its :func:`~designer.model.discrete_system`)."""
    ds = discrete_system(model)
    constants = [Constant(n, v) for n, v in sorted(model.parts.constants.items())]
    ir = lower_system(
        name=model.spec.name,
        dtype=model.spec.dtype,
        inputs=ds.inputs,
        params=ds.params,
        states=ds.states,
        signals=ds.signals,
        outputs=ds.outputs,
        constants=constants + [Constant("INPUT_MAX", model.spec.limits.input_max)],
        ts=model.ts,
        fast_powers=True,
        extra_roots=[ds.fault] + [e for e in ds.hold.values() if isinstance(e, sp.Symbol)],
        precompute=True,
    )
    ir.output_types = ds.output_types
    ir.guard = Guard(ds.fault, ds.hold)
    return ir


def lower_system(name, dtype, inputs, params, states, signals, outputs, constants, ts, advance=True,
                 fast_powers=False, extra_roots=(), precompute=False) -> StepIR:
    """Any system of named signals and states (the controller, or a simulated plant) as one step.

    ``inputs`` are :class:`designer.model.Input` records; ``params``, ``states``, ``signals`` the
    :mod:`designer.laws.base` records; ``outputs`` :class:`~designer.ir.OutputField` rows and
    ``constants`` :class:`~designer.ir.Constant` rows.  With ``advance=False`` the states are
    only read (an observation of the state), never updated.
    """
    body_exprs, update_syms = _assignments(signals, states if advance else [], ts)
    if fast_powers:
        body_exprs = _power_families(body_exprs)
    derived = []
    if precompute:
        body_exprs, derived = _hoist_params(body_exprs, {p.symbol for p in params})
    body = _shared_subexpressions(body_exprs)
    updates = [Update(st.name, sym) for st, sym in zip(states, update_syms)] if advance else []
    body = _live(body, {o.symbol for o in outputs} | {u.symbol for u in updates} | set(extra_roots))
    kinds, derived = _kinds(inputs, params, states, body, derived)
    return StepIR(
        name=name,
        dtype=dtype,
        inputs=[InputField(i.name, i.ctype, i.doc) for i in inputs],
        params=[ParamField(p.name, p.value, p.doc) for p in params],
        states=[StateField(st.name, st.init, st.doc) for st in states] if advance else [],
        constants=list(constants),
        body=body,
        outputs=list(outputs),
        updates=updates,
        kinds=kinds,
        derived=derived,
    )


def _assignments(signals, states, ts):
    """``(assignments, next-state symbols)``: the named signals, then each state's next value
    (its own ``next``, else a forward-Euler step) where it is not a named signal already."""
    body_exprs = [Assign(s.name, s.symbol, s.expr, "signal", s.doc) for s in signals]
    signal_syms = {s.symbol for s in signals}
    update_syms = []
    for st in states:
        nxt = st.next if st.next is not None else st.symbol + ts * st.rate
        if nxt in signal_syms:  # already a named signal: update from it directly
            update_syms.append(nxt)
            continue
        sym = sp.Symbol(f"{st.name}_next", real=True)
        body_exprs.append(Assign(sym.name, sym, nxt, "next", f"{st.name} at k+1"))
        update_syms.append(sym)
    return body_exprs, update_syms


def _shared_subexpressions(body_exprs):
    """The assignments with their common sub-expressions as ``cse<i>`` temporaries, each emitted
    just before its first use."""
    temps, reduced = sp.cse([a.expr for a in body_exprs], symbols=sp.numbered_symbols("cse", real=True),
                            order="canonical")  # fmt: skip
    temp_deps = {t: e for t, e in temps}
    emitted = set()
    body = []

    def emit_temps(expr):
        for sym in sorted(expr.free_symbols & set(temp_deps) - emitted, key=_temp_index):
            emit_temps(temp_deps[sym])
            if sym not in emitted:
                emitted.add(sym)
                body.append(Assign(sym.name, sym, temp_deps[sym], "temp"))

    for a, red in zip(body_exprs, reduced):
        emit_temps(red)
        body.append(dataclasses.replace(a, expr=red))
    return body


def _kinds(inputs, params, states, body, derived):
    """``(kinds, derived)``: every name's kind (input, param, state, local, derived), and the
    derived values the body still reads."""
    kinds = {}
    for i in inputs:
        kinds[i.symbol] = "input"
    for p in params:
        kinds[p.symbol] = "param"
    for st in states:
        kinds[st.symbol] = "state"
    for a in body:
        kinds[a.symbol] = "local"
    free = set().union(*[a.expr.free_symbols for a in body]) if body else set()
    derived = [d for d in derived if d.symbol in free]
    for d in derived:
        kinds[d.symbol] = "derived"
    return kinds, derived


def _hoist_params(body_exprs, params):
    """Move every sub-expression of parameters alone (Ts/T^2, 2kTs/T, beta - 1, -state_max, ...)
    out of the step: each becomes a derived value that <name>_init/<name>_retune compute once.
    Within a product or a sum, the parameter-only factors or terms are gathered into one."""
    table = {}

    def param_only(e):
        return e.free_symbols <= params and not e.is_Atom

    def derive(e):
        if e not in table:
            table[e] = sp.Symbol(f"pre{len(table)}", real=True)
        return table[e]

    def walk(e):
        if e.is_Atom:
            return e
        if e.free_symbols and e.free_symbols <= params:
            return derive(e)
        if e.is_Mul or e.is_Add:
            fixed = [a for a in e.args if a.free_symbols <= params]
            rest = [walk(a) for a in e.args if not a.free_symbols <= params]
            if len(fixed) > 1 or (len(fixed) == 1 and param_only(fixed[0]) and fixed[0].free_symbols):
                folded = e.func(*fixed)
                fixed = [derive(folded) if folded.free_symbols else folded]
            return e.func(*fixed, *rest)
        return e.func(*[walk(a) for a in e.args])

    out = [dataclasses.replace(a, expr=walk(a.expr)) for a in body_exprs]
    return out, [Derived(sym.name, sym, e) for e, sym in table.items()]


def _root(a, d, name, label=None):
    """|v|^d for 0 < d < 1, cheapest first.  Returns (extra signals, R = |v|^d, |v|^(1-d) or
    None): where the denominator of d is 2 or 3, one square or cube root r gives both,
    R = r^n and |v|^(1-d) = r^(m-n) -- no division; otherwise one pow for R.  ``label``: the
    value's name in the comments (default ``name``)."""
    if d.is_Rational and int(d.q) in (2, 3):
        n, m = int(d.p), int(d.q)
        root = Cbrt(a) if m == 3 else sp.sqrt(a)
        sym = sp.Symbol(f"{'cbrt' if m == 3 else 'sqrt'}_{name}", real=True)
        extra = [Assign(sym.name, sym, root, "signal", f"{'cube' if m == 3 else 'square'} root of |{label or name}|")]
        return extra, sym**n, sym ** (m - n)
    return [], sp.Pow(a, d, evaluate=False), None


def _power_families(body_exprs):
    """One transcendental evaluation per signed base instead of one per power.

    The laws use sig(v)^(1+d) together with sig(v)^(1-d) (NTSM: p/q and 2 - p/q; NTSMC: beta
    and 2 - beta; CFTC: gamma and 2 - gamma).  With R = |v|^d (one cbrt, sqrt or pow):
    sig(v)^(1+d) = v R and sig(v)^(1-d) = v / R, the latter 0 where R = 0 (v = 0); R > 0 for
    every non-zero v, subnormals included, as d < 1.
    """
    sigs = {}
    for a in body_exprs:
        for node in a.expr.atoms(Sig):
            sigs.setdefault(node.args[0], set()).add(node.args[1])
    replace, new = {}, {}
    for base, exps in sigs.items():
        for a in sorted(exps, key=sp.default_sort_key):
            # the partner 2 - a as it is spelled in the expressions, so that xreplace finds it
            b = next((x for x in exps if sp.cancel(x - (2 - a)) == 0), None)
            if a == 1 or b is None:
                continue
            d = sp.cancel(a - 1)
            if d.is_negative or (d.is_positive is None and d.could_extract_minus_sign()):
                continue  # take the pair from its other member, whose d is the positive one
            name = base.name if base.is_Symbol else f"v{len(new)}"
            abs_sym = sp.Symbol(f"abs_{name}", real=True)
            r_sym = sp.Symbol(f"pow_{name}", real=True)
            extra, r_expr, low = _root(abs_sym, d, name)
            new[base] = [Assign(abs_sym.name, abs_sym, sp.Abs(base), "signal", f"|{name}|"), *extra,
                         Assign(r_sym.name, r_sym, r_expr, "signal", f"|{name}|^({d}): one root for both powers")]  # fmt: skip
            replace[Sig(base, 1 + d)] = base * r_sym
            other = Sig(base, b)
            if low is not None:
                # sign(v)|v|^(1-d), exactly 0 at v = 0; a select rather than copysign keeps the
                # step within what static analysers' libc models know
                replace[other] = Select(Positive(-base), -low, low)
            else:
                replace[other] = Select(Positive(r_sym), base / r_sym, 0)
    _lone_powers(sigs, replace, new)
    if not replace:
        return body_exprs
    out = []
    pending = dict(new)
    for base in list(pending):  # inputs and states: the roots go first
        if not any(a.symbol == base for a in body_exprs):
            out += pending.pop(base)
    for a in body_exprs:
        out.append(dataclasses.replace(a, expr=a.expr.xreplace(replace)))
        if a.symbol in pending:
            out += pending.pop(a.symbol)
    return out


def _lone_powers(sigs, replace, new):
    """A signed power with no partner whose exponent has the denominator 2 or 3 (Levant's
    sign(z0 - x) |z0 - x|^(1/2), the super-twisting law's sigma^(1/2)) through the same square or
    cube root instead of libm's pow: sig(v)^a = +-R for 0 < a < 1 and v R for 1 < a < 2,
    R = |v|^(a mod 1) (a square root is correctly rounded in C and Python alike)."""
    for base, exps in sigs.items():
        for a in sorted(exps, key=sp.default_sort_key):
            if Sig(base, a) in replace or not (a.is_Rational and 0 < a < 2 and a != 1 and int(a.q) in (2, 3)):
                continue
            d = a if a < 1 else a - 1
            label = base.name if base.is_Symbol else f"v{len(new)}"
            name = f"{label}_{int(d.p)}_{int(d.q)}"  # apart from a pair's names on the same base
            abs_sym = sp.Symbol(f"abs_{name}", real=True)
            extra, r_expr, _ = _root(abs_sym, d, name, label)
            lines = [Assign(abs_sym.name, abs_sym, sp.Abs(base), "signal", f"|{label}|"), *extra]
            if r_expr.is_Symbol:  # the root itself (|v|^(1/2)): no copy of it
                r_sym = r_expr
            else:
                r_sym = sp.Symbol(f"pow_{name}", real=True)
                lines.append(Assign(r_sym.name, r_sym, r_expr, "signal", f"|{label}|^({d})"))
            new.setdefault(base, []).extend(lines)
            replace[Sig(base, a)] = Select(Positive(-base), -r_sym, r_sym) if a < 1 else base * r_sym


def _live(body, roots):
    """Drop assignments nothing reads (an unused local would also be a compiler warning)."""
    needed = set(roots)
    keep = []
    for a in reversed(body):
        if a.symbol in needed:
            keep.append(a)
            needed |= a.expr.free_symbols
    return list(reversed(keep))


def _temp_index(sym):
    return int(sym.name[3:])
