"""Checks of the Section V comparison laws (FOSM, NTSMC, PID, FTSMC, CFTC).

Each law gets the conditions its own theory states, proven on the spec's objects where they
are identities, and the simulated nominal loop (l.sim) that every law shares.  Where a condition
needs a bound D of |w|, it is taken from [simulation].disturbance by the triangle inequality
(|sin|, |cos| <= 1): a proven upper bound, never a sampled maximum.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..symbolic import Sig
from ..symbolic.filters import s
from ..symbolic.lti import euler_step_bound_numeric, hurwitz_conditions
from ..symbolic.proof import abs_bound, along, branches, quadrant_derivative, same
from ..util.numbers import number
from .results import CheckResult, by_proof


def _fmt(x):
    return number(float(x))


def disturbance_bound(model):
    """(D, text): a proven bound of |w(t)| from [simulation], or (None, why not)."""
    sim = model.spec.simulation
    if sim is None:
        return None, "no [simulation] disturbance in the spec"
    d = abs_bound(sim.disturbance, sim.t)
    if d is None:
        return None, f"no bound evident for w = {sim.disturbance_text} (it depends on the state or is not a trig sum)"
    return float(d), f"|w| <= D = {_fmt(d)} (triangle inequality on w = {sim.disturbance_text})"


def _numeric(model, names):
    """The spec's values of the named exponents, as the exact rationals their decimals denote
    (1.1 -> 11/10), so that powers of the same base combine exactly in the proof."""
    return {model.sym(n): sp.Rational(repr(v)) for n, v in ((p.name, p.value) for p in model.params) if n in names}


def _sigma_dot_check(model, cid, title, expected, exponents=()):
    """sigma' along e1' = e2, e2' = tau + w equals ``expected(sigma_symbol, w)`` on every e2 branch."""
    e1, e2 = model.e1, model.e2
    sig = model.sym("sigma")
    w = sp.Symbol("w", real=True)
    t = sp.Symbol("t", positive=True)
    num = _numeric(model, exponents)
    sigma_e = model.expand(sig, keep={e1, e2}).subs(num)
    tau = model.expand(model.sym("tau"), keep={e1, e2, sig}).subs(model.sym("ude_enable"), 1).subs(num)
    got = along(sigma_e, e1, e2, tau + w, t)
    want = branches(expected(sig, w).subs(num), e2, t)
    return by_proof(cid, title, same(got, want), "proven on e2 > 0, e2 < 0 and e2 = 0", "sigma' differs from the law's theory")


def _reach(model, cid, rho_name, factor_text):
    rho = dict((p.name, p.value) for p in model.params)[rho_name]
    D, why = disturbance_bound(model)
    title = f"reaching condition {rho_name} > D"
    if D is None:
        return CheckResult(cid, title, "warning", f"UNPROVEN: cannot check {rho_name} > sup|w|: {why}", status="unproven")
    return by_proof(cid, title, rho > D,
                 f"{rho_name} = {rho:g} > {why}: sigma sigma' <= -{factor_text}({rho_name} - D)|sigma| < 0",
                 f"{rho_name} = {rho:g} <= D: {why}; the sliding condition {rho_name} > D is violated")  # fmt: skip


def surface_motion(model, cid, e2_on, describe):
    """The motion on sigma = 0: ``e2_on(e1)`` is verified to solve sigma(e1, e2) = 0 on the sign
    branches of e1, and ``describe(e1' = e2_on)`` words what follows from it."""
    e1, e2 = model.e1, model.e2
    t = sp.Symbol("t", positive=True)
    sigma_e = model.expand(model.sym("sigma"), keep={e1, e2})
    num = _numeric(model, [p.name for p in model.params])
    on = branches(sigma_e.subs(e2, e2_on).subs(num), e1, t)
    ok = all(sp.simplify(v) == 0 for v in on.values())
    return by_proof(cid, "motion on the surface", ok, describe(), "the stated motion does not solve sigma = 0")


def _finite_time(r):
    """t_s of e1' = -sig(e1)^r from |e1| = 1, integrated: 1/(1 - r) for r < 1 (None: not finite)."""
    xi, E = sp.Symbol("xi", positive=True), sp.Symbol("E", positive=True)
    if r >= 1:
        return None
    return sp.simplify(sp.integrate(xi ** (-r), (xi, 0, E)).subs(E, 1))


# --------------------------------------------------------------------------- FOSM
def fosm_checks(model, verdict=None):
    e1, e2 = model.e1, model.e2
    rho, beta = model.sym("rho"), model.sym("beta")
    out = [
        _sigma_dot_check(model, "sm.a", "sigma' = (1 - beta) e2 - rho sign(sigma) + w",
                         lambda sig, w: (1 - beta) * e2 - rho * sp.sign(sig) + w),  # fmt: skip
    ]
    b = model.gain_record.beta
    if b == 1.0:
        out.append(_reach(model, "sm.b", "rho", ""))
    else:
        out.append(CheckResult("sm.b", "reaching condition rho > D", "warning", status="unproven",
                               message=f"UNPROVEN: beta = {b:g} != 1 leaves (1 - beta) e2 in sigma': reaching needs "
                               "rho > |(1 - beta) e2 + w|, which depends on the state"))  # fmt: skip
    out.append(surface_motion(model, "sm.c", -e1,
                              lambda: "on sigma = e1 + e2 = 0: e2 = -e1, so e1' = -e1: exponential, not finite-time "
                              "convergence (proven on e1 > 0, e1 < 0, e1 = 0)"))  # fmt: skip
    return out


# --------------------------------------------------------------------------- NTSMC
def ntsmc_checks(model, verdict=None):
    e1, e2 = model.e1, model.e2
    rho, beta = model.sym("rho"), model.sym("beta")
    out = [
        _sigma_dot_check(model, "sm.a", "sigma' = beta |e2|^(beta-1) (-rho sign(sigma) + w)",
                         lambda sig, w: beta * sp.Abs(e2) ** (beta - 1) * (-rho * sp.sign(sig) + w),
                         exponents=("beta",)),  # fmt: skip
        _reach(model, "sm.b", "rho", "beta |e2|^(beta-1) "),
    ]
    b = sp.Rational(repr(model.gain_record.beta))
    ts = _finite_time(1 / b)
    out.append(surface_motion(
        model, "sm.c", -Sig(e1, 1 / b),
        lambda: f"on sigma = 0: e2 = -sig(e1)^(1/beta), e1' = -sig(e1)^(1/beta) = -sig(e1)^({1 / b}): finite time, "
                f"t_s = |e1|^(1-1/beta)/(1-1/beta) = {float(ts):.4g} s for |e1| = 1; on e2 = 0, e2' = -rho sign(sigma): "
                "not an attractor"))  # fmt: skip
    return out


# --------------------------------------------------------------------------- PID
def linear_loop_check(model):
    """A linear law: the loop's characteristic polynomial and Routh-Hurwitz, and Euler at Ts."""
    from ..analysis.transfer import error_jacobian  # python-control: loaded only when a check runs

    X, J = error_jacobian(model)  # the loop is linear: its Jacobian at the origin is the loop
    J = sp.simplify(J)
    char = sp.factor((s * sp.eye(len(X)) - J).det())
    conds = []
    for factor, _ in sp.factor_list(char, s)[1]:
        conds += [c for c in hurwitz_conditions(factor, s) if c not in conds]
    vals = model.param_values
    evaluated = [(c, float(c.subs(vals))) for c in conds]
    eig = np.linalg.eigvals(np.array(J.subs(vals), dtype=float))
    ts = model.spec.sample_time
    rad = float(max(abs(1 + ts * eig)))
    ts_max = euler_step_bound_numeric(eig)
    ok = all(v > 0 for _, v in evaluated) and rad < 1 - 1e-12
    txt = "; ".join(f"{c} > 0: {_fmt(v)}" for c, v in evaluated if c.is_positive is not True) or "all coefficients positive"
    msg = (f"det(sI - A) = {sp.expand(char)}; Routh-Hurwitz: {txt}; forward Euler at Ts: |eig| = {rad:.6f} "
           f"(stable for Ts < {_fmt(ts_max)} s)")  # fmt: skip
    data = {"characteristic_polynomial": str(char), "hurwitz_conditions": [str(c) for c, _ in evaluated],
            "euler_max_Ts_loop": ts_max}  # fmt: skip
    return by_proof("l", "closed loop (linear)", ok, msg, "UNSTABLE: " + msg, data)


def pid_checks(model, verdict=None):
    """PID is linear: its loop is proven by Routh-Hurwitz (and measured by l.sim like every law)."""
    return [linear_loop_check(model)]


# --------------------------------------------------------------------------- FTSMC
def ftsmc_checks(model, verdict=None):
    h = model.sym("h")
    zi, zd = model.sym("zi"), model.sym("zd")
    f, g = model.plant_fg()
    rates = {st.symbol: st.rate for st in model.states}
    # the integral runs on the nominal acceleration with the applied u, so z' = y' - (f + g u) = w
    ok_int = sp.simplify(rates[zi] - (f + g * model.sym("u"))) == 0
    zsym = model.sym("z")
    W, Zs, Zds = sp.Symbol("W"), sp.Symbol("Z"), sp.Symbol("Zd")
    # Laplace domain with z' = w: Z = W/s; zd' = rate(z, zd) solved for Zd; w_hat from the model's signal
    Zd = sp.solve(sp.Eq(s * Zds, rates[zd].subs({zsym: Zs, zd: Zds})), Zds)[0]
    w_hat = model.expand(model.sym("w_hat"), keep={zsym}).subs({zsym: Zs, zd: Zd})
    tf = sp.simplify(w_hat.subs(Zs, W / s) / W)
    ok_tf = sp.simplify(tf - 1 / (h * s + 1)) == 0
    hv = model.gain_record.h
    ts = model.spec.sample_time
    ok = ok_int and ok_tf and ts < 2 * hv
    return [
        by_proof("sm.a", "disturbance compensator", ok,
              f"z = y - integral(f + g u) integrates w, and s/(hs+1) z = w_hat = w/(h s + 1) (from the generated "
              f"states); forward Euler needs Ts < 2h = {_fmt(2 * hv)} s, Ts = {ts:g} s"),  # fmt: skip
        ftsmc_lyapunov(model),
    ]


def ftsmc_lyapunov(model):
    """(sm.b): with w_hat = w, V = lam |e1|^(1+a)/(1+a) + e2^2/2, a = alpha/(2 - alpha), has
    V' = -mu |e2|^(1+alpha) <= 0 -- proven on the quadrants; LaSalle then gives asymptotic
    stability (V' = 0 forces e2 = 0, and e2' = 0 there forces e1 = 0).  Finite time follows from
    the law's homogeneity of negative degree ([44]'s theorem, cited, not re-proven)."""
    e1, e2 = model.e1, model.e2
    num = _numeric(model, ("alpha",))
    mu, lam, alpha = model.sym("mu"), model.sym("lam"), num[model.sym("alpha")]
    a = alpha / (2 - alpha)
    # e2' = tau + w with u_n = -w_hat = -w: the law's tau without its compensation
    tau = model.expand(model.sym("tau"), keep={e1, e2, model.sym("u_n")}).subs(model.sym("u_n"), 0).subs(num)
    V = lam * sp.Abs(e1) ** (1 + a) / (1 + a) + e2**2 / 2
    dV, (_, b) = quadrant_derivative(V, e1, e2, tau)
    want = -mu * b ** (1 + alpha)
    ok = all(sp.simplify(v - want) == 0 for v in dV.values())
    return by_proof("sm.b", "Lyapunov function, w_hat = w [44]", ok,
                 f"V = lam |e1|^({1 + a})/({1 + a}) + e2^2/2 has V' = -mu |e2|^({1 + alpha}) <= 0 on every quadrant (the "
                 "axes by continuity); V' = 0 forces e2 = 0 and there e2' = -lam sig(e1)^a = 0 forces e1 = 0, so by "
                 "LaSalle the origin is asymptotically stable; finite time by [44]'s homogeneity theorem (cited)",
                 "V' of the law's Lyapunov function is not -mu |e2|^(1+alpha)")  # fmt: skip


# --------------------------------------------------------------------------- CFTC
def cftc_checks(model, verdict=None):
    e2 = model.e2
    beta, gamma, k1, k2, power = (model.sym(n) for n in ("beta", "gamma", "k1", "k2", "power"))
    out = [
        _sigma_dot_check(
            model, "sm.a", "sigma' = gamma beta |e2|^(gamma-1) (-k1 sigma - k2 sig(sigma)^p + w)",
            lambda sig, w: gamma * beta * sp.Abs(e2) ** (gamma - 1) * (-k1 * sig - k2 * Sig(sig, power) + w),
            exponents=("gamma", "power"),
        ),  # fmt: skip
    ]
    D, why = disturbance_bound(model)
    v = model.gain_record
    if D is None:
        out.append(CheckResult("sm.b", "practical sliding band", "warning", f"UNPROVEN: cannot bound sigma: {why}",
                               status="unproven"))  # fmt: skip
    else:
        # k1 s + k2 s^p = D has one positive root: the band the reaching law cannot enter below
        lo, hi = 0.0, max(D / v.k1, (D / v.k2) ** (1 / v.power))
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if v.k1 * mid + v.k2 * mid ** v.power < D else (lo, mid)
        out.append(by_proof("sm.b", "practical sliding band", True,
                         f"{why}: sigma enters |sigma| <= {hi:.3g} (root of k1 s + k2 s^p = D) in finite time; "
                         "a continuous law reaches a band, not sigma = 0, under a persistent w"))  # fmt: skip
    return out
