"""Checks of a custom law (``law = "custom"``): what the tool can derive, and nothing it cannot.

``c.sigma``
    with a signal ``sigma``: its time derivative along the nominal error loop, e1' = e2,
    e2' = tau + w (the compensation (2) exact, u unsaturated, the estimator on), derived and
    reported -- an identity of the spec's own expressions, not a stability claim;
``c.V``
    with ``[controller.lyapunov] V``: V' <= 0 along the same loop with w = 0, attempted by
    sign-branch proofs: every argument of a sign, |.| or sig(.) is made a variable of its own,
    each of its three sign cases is substituted with a positive symbol, and sympy's assumptions
    (the gains carry their values' signs) must show each branch non-positive.  ``proven``, or
    ``unproven`` (a warning: the tool found no argument), or ``violated`` where a branch is
    provably positive.

Closed-loop stability, margins and estimation error are measured by the battery (l.sim, est,
m), as for every law: a custom law passes nothing on an argument the tool did not make.
"""

from __future__ import annotations

import itertools
import math

import sympy as sp

from ..symbolic import Sig
from .results import CheckResult

__all__ = ["custom_checks", "lyapunov_branches", "MAX_SIGN_ARGUMENTS", "MAX_EXPANDED_TERMS", "expanded_terms"]

#: the Lyapunov proof splits on at most this many distinct sign arguments (3^n branches)
MAX_SIGN_ARGUMENTS = 3
#: a derivation is attempted only when the expanded expression has at most this many terms (by
#: :func:`expanded_terms`, before anything is expanded): ``(e1 + e2 + 1)**64`` alone expands to
#: 2145 terms and its derivative along the loop to far more -- minutes of sympy for a sentence
MAX_EXPANDED_TERMS = 500


def expanded_terms(expr, cap: int = 10**9) -> int:
    """An upper bound of the terms ``sp.expand`` makes of ``expr`` or of any sub-expression (a
    function's argument is expanded too), computed on the unexpanded tree: a sum adds, a product
    multiplies, a positive integer power n of t terms has at most C(t + n - 1, n); capped."""
    memo, worst = {}, 1

    def terms(e):
        nonlocal worst
        if e in memo:
            return memo[e]
        if e.is_Add:
            r = sum(terms(a) for a in e.args)
        elif e.is_Mul:
            r = 1
            for a in e.args:
                r = min(cap, r * terms(a))
        elif e.is_Pow and e.exp.is_Integer and e.exp > 0:
            b, n = terms(e.base), int(e.exp)
            r = 1 if b == 1 else math.comb(min(b, cap) + n - 1, n)
        else:
            for a in e.args:
                terms(a)
            r = 1
        memo[e] = r = min(r, cap)
        worst = max(worst, r)
        return r

    terms(sp.sympify(expr))
    return worst


def _too_large(expr) -> int | None:
    """The term bound of ``expr`` when it is above :data:`MAX_EXPANDED_TERMS`, else None."""
    n = expanded_terms(expr)
    return n if n > MAX_EXPANDED_TERMS else None


def _exact(expr):
    """Floats as the exact rationals they denote: 0.5*2 is 1 in the proof, as over the reals."""
    return expr.xreplace({f: sp.Rational(f) for f in expr.atoms(sp.Float)})


def _loop(model):
    """(variables, derivative map) of the nominal error loop: e1, e2 and the law's states."""
    e1, e2 = model.e1, model.e2
    ude = model.sym("ude_enable")
    states = [st.symbol for st in model.states]
    keep = {e1, e2, *states}
    tau = model.expand(model.sym("tau"), keep=keep).subs(ude, 1)
    rates = {st.symbol: model.expand(st.rate, keep=keep).subs(ude, 1) for st in model.states}
    return [e1, e2, *states], tau, rates


def _derivative(expr, variables, tau, rates, w):
    e1, e2 = variables[0], variables[1]
    d = sp.diff(expr, e1) * e2 + sp.diff(expr, e2) * (tau + w)
    for z, rate in rates.items():
        d += sp.diff(expr, z) * rate
    return d


def _foreign(expr, variables, model):
    """Symbols of ``expr`` that are neither loop variables nor parameters (x, xd, u ...)."""
    params = {p.symbol for p in model.params}
    return sorted(str(s) for s in expr.free_symbols - set(variables) - params)


def sigma_derivative(model) -> CheckResult:
    """c.sigma (module docstring)."""
    variables, tau, rates = _loop(model)
    sigma = model.expand(model.sym("sigma"), keep=set(variables))
    w = sp.Symbol("w", real=True)
    foreign = _foreign(sigma, variables, model) + _foreign(tau, variables, model)
    if foreign:
        return CheckResult("c.sigma", "sigma' derived", "pass", f"not derived: sigma or tau reads {', '.join(foreign)} "
                           "beside the errors and the law's states", status="not_applicable")  # fmt: skip
    raw = _derivative(sigma, variables, tau, rates, w)
    big = _too_large(raw)
    if big is not None:
        return CheckResult("c.sigma", "sigma' derived", "warning", f"UNPROVEN: sigma' not derived: expanded it would have "
                           f"up to {big:.3g} terms (the limit is {MAX_EXPANDED_TERMS})", status="unproven")  # fmt: skip
    d = sp.expand(raw)
    note = " (where sig(a, r) with r < 1 appears: for a != 0)" if d.has(Sig) or sigma.has(Sig) else ""
    return CheckResult("c.sigma", "sigma' derived", "pass",
                       f"along e1' = e2, e2' = tau + w (nominal, unsaturated, estimator on): sigma' = {_spelled(d)}{note}; a "
                       "derivation, not a stability claim", data={"sigma_dot": str(d)}, status="proven")  # fmt: skip


def _spelled(expr) -> str:
    """An expression as the spec writes it (``sig``, not the node's class name ``Sig``)."""
    return str(expr).replace("Sig(", "sig(")


def _sign_arguments(expr):
    args = []
    for node in sp.preorder_traversal(expr):
        a = None
        if isinstance(node, (sp.sign, sp.Abs)):
            a = node.args[0]
        elif isinstance(node, Sig):
            a = node.args[0]
        if a is not None and not a.is_number and a not in args:
            args.append(a)
    return args


def lyapunov_branches(expr, variables):
    """``expr`` on every sign case of its sign arguments: ``[(description, branch expression)]``,
    or None when an argument cannot be made a variable (more than :data:`MAX_SIGN_ARGUMENTS`, or
    not linear in a loop variable not yet used)."""
    args = _sign_arguments(expr)
    if len(args) > MAX_SIGN_ARGUMENTS:
        return None
    subs, used, newvars = {}, set(), []
    for j, a in enumerate(args):
        a = a.xreplace(subs)
        s = sp.Symbol(f"s{j}", real=True)
        for v in variables:  # solve a = s for a variable it is linear in
            if v in used or not a.has(v):
                continue
            coeff = sp.diff(a, v)
            if coeff.is_number and coeff != 0 and not sp.diff(a, v, 2).has(v):
                sol = sp.solve(sp.Eq(a, s), v)
                if len(sol) == 1:
                    subs = {k: val.xreplace({v: sol[0]}) for k, val in subs.items()}
                    subs[v] = sol[0]
                    used.add(v)
                    newvars.append((s, str(args[j])))
                    break
        else:
            return None
    base = expr.xreplace(subs) if subs else expr
    out = []
    for signs in itertools.product("+-0", repeat=len(newvars)):
        rep, txt = {}, []
        for (s, name), sg in zip(newvars, signs):
            t = sp.Symbol(f"{s.name}_pos", positive=True)
            rep[s] = {"+": t, "-": -t, "0": 0}[sg]
            txt.append(f"{name} {'>' if sg == '+' else '<' if sg == '-' else '='} 0")
        out.append((", ".join(txt) or "everywhere", sp.simplify(base.subs(rep))))
    return out


def lyapunov_check(model) -> CheckResult:
    """c.V (module docstring)."""
    title = "Lyapunov candidate V' <= 0"
    V_text = model.parts.record.lyapunov
    variables, tau, rates = _loop(model)
    V = model.expand(V_text, keep=set(variables))
    foreign = _foreign(V, variables, model) + _foreign(tau, variables, model)
    if foreign:
        return CheckResult("c.V", title, "warning", f"UNPROVEN: V or tau reads {', '.join(foreign)} beside the errors "
                           "and the law's states", status="unproven")  # fmt: skip
    raw = _derivative(V, variables, tau, rates, sp.S.Zero)
    big = _too_large(raw)
    if big is not None:
        return CheckResult("c.V", title, "warning", f"UNPROVEN: V' not derived: expanded it would have up to {big:.3g} "
                           f"terms (the limit is {MAX_EXPANDED_TERMS}); no sign-branch proof attempted",
                           status="unproven")  # fmt: skip
    dV = _exact(sp.expand(raw))
    where = "along e1' = e2, e2' = tau (nominal, unsaturated, estimator on, w = 0)"
    # first for every gain of the spec's signs; failing that, at the spec's gains
    values = {p.symbol: sp.Rational(repr(float(p.value))) for p in model.params if p.name in _gain_names(model)}
    attempts = [("for every gain of the spec's signs", dV), ("at the spec's gains", sp.expand(dV.xreplace(values)))]
    data = {"V_dot": str(dV)}
    verdict = None
    for scope, expr in attempts:
        branches = lyapunov_branches(expr, variables)
        if branches is None:
            verdict = ("unproven", f"UNPROVEN: V' = {_spelled(dV)} {where}: its sign arguments cannot be split into "
                       "sign cases here")  # fmt: skip
            continue
        data["branches"] = [[d, str(e)] for d, e in branches]
        bad = [(d, e) for d, e in branches if e.is_positive]
        unknown = [(d, e) for d, e in branches if e.is_nonpositive is not True and not e.is_positive]
        if not bad and not unknown:
            data["scope"] = scope
            return CheckResult("c.V", title, "pass", f"V' = {_spelled(dV)} {where} is <= 0 {scope}, on each sign "
                               f"case ({'; '.join(f'{d}: {_spelled(e)}' for d, e in branches)})", data,
                               status="proven")  # fmt: skip
        if bad:
            d, e = bad[0]
            verdict = ("violated", f"VIOLATED {scope}: V' = {_spelled(dV)} {where}; on {d} it is {_spelled(e)} > 0")
        elif verdict is None or verdict[0] == "unproven":
            d, e = unknown[0]
            verdict = ("unproven", f"UNPROVEN: V' = {_spelled(dV)} {where}; on {d} it is {_spelled(e)} {scope}, whose "
                       "sign the tool cannot establish")  # fmt: skip
    return CheckResult("c.V", title, "warning", verdict[1], data, status=verdict[0])


def _gain_names(model) -> set:
    d = model.parts.record.definition
    return {n for n, _ in d.gains}


def custom_checks(model, verdict=None) -> list[CheckResult]:
    """The checks of a custom law (module docstring); ``verdict`` (battery (a)) is unused: the
    measured checks report it for every law."""
    out = []
    names = {s.name for s in model.parts.signals}
    if "sigma" in names:
        out.append(sigma_derivative(model))
    if model.parts.record.lyapunov is not None:
        out.append(lyapunov_check(model))
    return out
