"""Checks (b)-(l) of the NTSM+UDE law, proven on the spec's own symbolic objects.

Identities in e2 are proven on the three sign cases e2 = t > 0, e2 = -t < 0 and e2 = 0, where
every real root resolves to an ordinary power of the positive symbol t; derivatives with
respect to e2 are taken on each branch, never through a derivative rule of the signed power,
so the proofs do not rest on the code's own definitions.  The paper's equations are written out
here independently of the law module and compared with what the law module built -- with the
surface gain beta of sigma = e1 + beta e2^(p/q) (beyond the paper, whose (5) is beta = 1) kept as a
positive symbol, so that each proof holds for every beta > 0.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import sympy as sp

from ..model import Model, build_model
from ..symbolic import rpow
from ..symbolic.filters import Filter, s, transfer
from ..symbolic.lti import euler_step_bound, euler_step_bound_numeric, hurwitz_conditions
from ..symbolic.proof import along as _along
from ..symbolic.proof import branches as _branches
from ..symbolic.proof import same as _same
from ..symbolic.serial import dumps, loads
from ..util.cache import json_cached
from ..util.numbers import number
from .results import W_HAT_EXACT, CheckResult, by_proof


# --------------------------------------------------------------------------- helpers
def _fmt(x):
    return number(float(x))


@dataclasses.dataclass
class _Ctx:
    model: Model
    p: int
    q: int
    a: sp.Rational
    rho: sp.Symbol
    beta: sp.Expr  # the surface gain (a positive symbol; the paper's beta = 1)
    e1: sp.Symbol
    e2: sp.Symbol
    t: sp.Symbol
    sigma_e: sp.Expr  # sigma(e1, e2) as the law built it
    u_eq_sigma: sp.Expr  # u_eq(e2, sigma) as the law built it
    u_eq_e: sp.Expr  # u_eq(e1, e2)
    filt: Filter
    values: dict


def _ctx(model):
    rec = model.parts.record
    e1, e2 = model.e1, model.e2
    sig = model.sym("sigma")
    return _Ctx(
        model=model,
        p=rec.p,
        q=rec.q,
        a=sp.Rational(rec.p, rec.q),
        rho=rec.rho,
        beta=rec.beta,
        e1=e1,
        e2=e2,
        t=sp.Symbol("t", positive=True),
        sigma_e=model.expand(sig, keep={e1, e2}),
        u_eq_sigma=model.expand(model.sym("u_eq"), keep={e1, e2, sig}),
        u_eq_e=model.expand(model.sym("u_eq"), keep={e1, e2}),
        filt=rec.filter,
        values=model.param_values,
    )


def ntsm_ude_checks(model, verdict=None):
    """Checks (b)-(l) of the paper's law; ``verdict`` is battery (a)'s, or a callable returning it
    (the battery may still be running while the proofs are made).  (b)-(j) depend on the
    design's structure alone and are cached under it; (k) and (l) are evaluated at its numbers."""
    c = _ctx(model)

    def structural():
        proofs = (sigma_dot_is_6(c), sigma_dot_is_9(c), reaching_17(c), e2_zero_not_attractor(c), finite_time_20(c),
                  estimator_14(c), estimation_error_22_25(c), filter_gf(c), pq_boundaries(c))  # fmt: skip
        return {"proofs": [r.as_dict() for r in proofs], "k": _euler_structure(c), "l": _loop_structure(c)}

    cached = json_cached("ntsm_ude", model.structure(), structural)
    proofs = [CheckResult.from_dict(d) for d in cached["proofs"]]
    return proofs + [euler_estimator(c, cached["k"]), closed_loop_with_estimator(c, verdict, cached["l"])]


# --------------------------------------------------------------------------- (b)-(f)
def sigma_dot_is_6(c):
    """(b): sigma' of (5) is (6)."""
    tau, w = sp.Symbol("tau", real=True), sp.Symbol("w", real=True)
    got = _along(c.sigma_e, c.e1, c.e2, tau + w, c.t)
    paper6 = c.e2 + c.beta * c.a * rpow(c.e2, c.p - c.q, c.q) * (tau + w)
    ok = _same(got, _branches(paper6, c.e2, c.t))
    msg = (
        f"d/dt (e1 + beta e2^({c.p}/{c.q})) = e2 + beta ({c.p}/{c.q}) e2^({c.p - c.q}/{c.q}) (tau + w) "
        "on e2 > 0, e2 < 0 and e2 = 0, for every beta > 0 (the paper's (6): beta = 1)"
    )
    return by_proof("b", "sigma' of (5) is (6)", ok, msg, "sigma' differs from (6)")


def sigma_dot_is_9(c):
    """(c): with (7)-(8), sigma' is (9)."""
    u_n, w = sp.Symbol("u_n", real=True), sp.Symbol("w", real=True)
    got = _along(c.sigma_e, c.e1, c.e2, c.u_eq_e + u_n + w, c.t)
    paper9 = -c.beta * c.a * rpow(c.e2, c.p - c.q, c.q) * (c.rho * c.sigma_e - u_n - w)
    ok = _same(got, _branches(paper9, c.e2, c.t))
    msg = ("with tau = u_eq + u_n and the law's u_eq = -(q/(beta p)) e2^(2-p/q) - rho sigma, sigma' = -beta (p/q) "
           "e2^(p/q-1) (rho sigma - u_n - w) for every beta > 0 (the paper's (9): beta = 1)")
    return by_proof("c", "sigma' with (7)-(8) is (9)", ok, msg, "sigma' differs from (9)")


def reaching_17(c):
    """(d): with w_hat = w, sigma sigma' = -(p rho/q) e2^(p/q-1) sigma^2 <= 0, by the parity of p - q."""
    w = sp.Symbol("w", real=True)
    got = _along(c.sigma_e, c.e1, c.e2, c.u_eq_e - w + w, c.t)  # u_n = -w_hat = -w
    got = {k: c.sigma_e.subs(c.e2, v) * got[k] for k, v in (("+", c.t), ("-", -c.t), ("0", 0))}
    paper17 = -c.beta * c.a * c.rho * rpow(c.e2, c.p - c.q, c.q) * c.sigma_e**2
    ok17 = _same(got, _branches(paper17, c.e2, c.t))
    # e2^((p-q)/q) as the real root (e2^(1/q))^(p-q): even power of a real number when p-q is even
    root = rpow(c.e2, 1, c.q) ** (c.p - c.q)
    even = (c.p - c.q) % 2 == 0
    nonneg = even and _same(_branches(root, c.e2, c.t), _branches(sp.Abs(c.e2) ** sp.Rational(c.p - c.q, c.q), c.e2, c.t))
    ok = ok17 and nonneg and c.beta.is_positive is True
    if not ok:
        return by_proof("d", "reaching condition (17)", False, "", "sigma sigma' does not reduce to (17) with a non-negative factor")
    zero = (
        "; on e2 = 0 it is 0 (p > q), so the reaching condition is not strict there -- see (e)"
        if c.p > c.q
        else "; strictly negative for sigma != 0 (p = q)"
    )
    return by_proof(
        "d", "reaching condition (17)", True,
        f"if ŵ = w (w_hat = w, (12)): sigma sigma' = -beta ({c.p} rho/{c.q}) |e2|^({c.p - c.q}/{c.q}) sigma^2 <= 0, "
        f"since p - q = {c.p - c.q} is even and beta > 0{zero}; (12) itself is not given by the estimator, see (h) "
        "and (l)",
        assumes=(W_HAT_EXACT,),
    )  # fmt: skip


def e2_zero_not_attractor(c):
    """(e): e2 = 0 is not an attractor off the surface, (18)-(19)."""
    sig = c.model.sym("sigma")
    paper18 = -sp.Rational(c.q, c.p) / c.beta * rpow(c.e2, 2 * c.q - c.p, c.q) - c.rho * sig
    ok18 = _same(_branches(c.u_eq_sigma, c.e2, c.t), _branches(paper18, c.e2, c.t))
    at0 = sp.simplify(c.u_eq_sigma.subs(c.e2, 0))
    ok19 = sp.simplify(at0 + c.rho * sig) == 0
    product_negative = sp.simplify(sig * at0 + c.rho * sig**2) == 0  # sigma*e2' = -rho sigma^2
    if not (ok18 and ok19 and product_negative):
        return by_proof("e", "e2 = 0 is not an attractor (18)-(19)", False, "", "e2' with (7) does not give (18)/(19)")
    lim_p = sp.limit(c.u_eq_sigma.subs(c.e2, c.t), c.t, 0, "+")
    lim_m = sp.limit(c.u_eq_sigma.subs(c.e2, -c.t), c.t, 0, "+")
    if sp.simplify(lim_p - lim_m) == 0:
        return by_proof(
            "e", "e2 = 0 is not an attractor (18)-(19)", True,
            "if ŵ = w (w_hat = w, (12)): e2' = -(q/(beta p)) e2^(2-p/q) - rho sigma (18) is continuous at e2 = 0 where it "
            "is -rho sigma (19), so sigma*e2' = -rho sigma^2 < 0 in a vicinity of e2 = 0: trajectories cross it",
            assumes=(W_HAT_EXACT,),
        )  # fmt: skip
    band = sp.simplify(sp.Rational(c.q, c.p) / (c.beta * c.rho))
    return by_proof(
        "e", "e2 = 0 is not an attractor (18)-(19)", False, "", fails="warning", failure=
        f"p/q = 2: e2' jumps at e2 = 0 from {lim_m} to {lim_p}; for |sigma| < {band} = {_fmt(band.subs(c.values))} "
        "both sides point at e2 = 0, which then attracts and holds e1 away from 0 -- the vicinity argument fails",
    )  # fmt: skip


def finite_time_20(c):
    """(f): on sigma = 0 the time from e1(0) to the origin is (20)."""
    e1, t = c.e1, c.t
    e2_on = -rpow(e1, c.q, c.p) / c.beta ** sp.Rational(c.q, c.p)  # the surface solved for e2: -(e1/beta)^(q/p)
    on_surface = all(sp.simplify(v) == 0 for v in _branches(c.sigma_e.subs(c.e2, e2_on), e1, t).values())
    odd = sp.simplify(e2_on.subs(e1, -t) + e2_on.subs(e1, t)) == 0
    E, x = sp.Symbol("E", positive=True), sp.Symbol("xi", positive=True)
    if c.p == c.q:
        ok = on_surface and odd
        # the claim (20) is refuted for p = q (a warning: the design is fine, the claim is not)
        return by_proof(
            "f", "finite time on the surface (20)", False, "", fails="warning" if ok else "error", failure=
            "p = q: on sigma = 0, e1' = -e1 decays exponentially; the origin is not reached in finite time and (20) "
            "does not apply" if ok else "the motion on sigma = 0 is not e1' = -e1",
        )  # fmt: skip
    # e1' = e2 = -(e1/beta)^(q/p) < 0 for e1 = xi > 0: t_s = integral_0^E d xi / (xi/beta)^(q/p)
    speed = -e2_on.subs(e1, x)
    ts = sp.simplify(sp.integrate(1 / speed, (x, 0, E)))
    paper20 = c.beta ** sp.Rational(c.q, c.p) * sp.Rational(c.p, c.p - c.q) * E ** (1 - sp.Rational(c.q, c.p))
    ok = on_surface and odd and sp.simplify(ts - paper20) == 0
    if not ok:
        return by_proof("f", "finite time on the surface (20)", False, "", "the reaching time on sigma = 0 differs from (20)")
    at_one = float((c.beta ** sp.Rational(c.q, c.p) * sp.Rational(c.p, c.p - c.q)).subs(c.values))
    return by_proof(
        "f", "finite time on the surface (20)", True,
        f"on sigma = 0, e1' = -(e1/beta)^({c.q}/{c.p}); integrating gives t_s = beta^({c.q}/{c.p}) {c.p}/{c.p - c.q} "
        f"|e1(t_r)|^(1 - {c.q}/{c.p}) (the paper's (20) at beta = 1; = {_fmt(at_one)} s for |e1| = 1 at the spec's "
        "beta), odd in e1",
    )  # fmt: skip


# --------------------------------------------------------------------------- estimator
def _paper_un_over_sigma(c):
    T = c.filt.T
    if c.filt.order == 1:
        return -c.rho / (T * s)  # (23)
    return -c.rho / (T**2 * s**2 + 2 * T * c.filt.k * s)  # (26)


def _realised_estimator(c):
    """The generated estimator's transfer sigma -> u_n (estimator on), from the law's state rates."""
    from ..analysis.transfer import estimator_matrices  # python-control: loaded only when a check runs

    A, B, C, D = estimator_matrices(c.model)
    return sp.simplify(transfer(A, B, C, D)), A


def _classical_estimator(c):
    """Transfers e2 -> w_hat and tau_applied -> w_hat of the generated classical UDE states."""
    m = c.model
    e2 = c.e2
    tau_a = sp.Symbol("tau_a", real=True)
    f, g = m.plant_fg()
    # express the applied u through the virtual control the plant received: u = (tau_a + xd'' - f)/g;
    # without [actuator] u is never saturated, tau_a is tau itself and the law reads tau directly
    u_of_tau = {m.sym("u"): (tau_a + m.sym("xd_ddot") - f) / g}
    if m.spec.actuator is None:
        u_of_tau[m.sym("tau")] = tau_a
    z = [st.symbol for st in m.states]
    rates = [sp.simplify(st.rate.xreplace(u_of_tau)) for st in m.states]
    wh = m.expand(m.sym("w_hat"), keep={e2})
    A = sp.Matrix([[sp.diff(r, zi) for zi in z] for r in rates])
    Be2 = sp.Matrix([[sp.diff(r, e2)] for r in rates])
    Bt = sp.Matrix([[sp.diff(r, tau_a)] for r in rates])
    C = sp.Matrix([[sp.diff(wh, zi) for zi in z]])
    De2 = sp.Matrix([[sp.diff(wh, e2)]])
    return transfer(A, Be2, C, De2), transfer(A, Bt, C, sp.zeros(1, 1)), A


def estimator_classical_is_gf(c):
    """(g) for the classical UDE: the generated states realise w_hat = Gf (e2' - tau) = Gf w."""
    t_e2, t_tau, _ = _classical_estimator(c)
    gf = c.filt.gf
    ok = sp.simplify(t_e2 - s * gf) == 0 and sp.simplify(t_tau + gf) == 0
    W = sp.Symbol("W")
    tau_a = sp.Symbol("tau_a")
    # in the loop e2' = tau_a + w, i.e. e2 = (tau_a + W)/s in the Laplace domain
    w_hat = sp.simplify(t_e2 * (tau_a + W) / s + t_tau * tau_a)
    ok = ok and sp.simplify(w_hat - gf * W) == 0
    return by_proof(
        "g", "classical UDE realises Gf(s)(e2' - tau)", ok,
        "the generated estimator has e2 -> w_hat = s Gf and tau -> w_hat = -Gf, so with e2' = tau + w (4) it gives "
        "w_hat = Gf w exactly -- no integral of sigma, unlike (14) of the paper's estimator",
        "the generated classical estimator does not realise Gf(s)(e2' - tau)",
    )  # fmt: skip


def estimator_14(c):
    """(g): (14) from (13); (23) for (21), (26) for (24); the generated estimator realises it."""
    if c.model.parts.record.estimator == "classical":
        return estimator_classical_is_gf(c)
    G, u_n, sig = sp.Symbol("G"), sp.Symbol("u_n"), sp.Symbol("sigma")
    sol = sp.solve(sp.Eq(u_n, -c.rho * G * sig + G * u_n), u_n)
    ok14 = len(sol) == 1 and sp.simplify(sol[0] - (-G / (1 - G) * c.rho * sig)) == 0
    with_filter = sp.simplify((-c.filt.gf / (1 - c.filt.gf)) * c.rho)
    ok_paper = sp.simplify(with_filter - _paper_un_over_sigma(c)) == 0
    realised, _ = _realised_estimator(c)
    ok_code = sp.simplify(realised - with_filter) == 0
    eq = "(23)" if c.filt.order == 1 else "(26)"
    if not (ok14 and ok_paper and ok_code):
        what = "(14)" if not ok14 else eq if not ok_paper else "the generated estimator"
        return by_proof("g", "estimator (13) -> (14)", False, "", f"{what} does not follow")
    return by_proof(
        "g", f"estimator (13) -> (14) -> {eq}", True,
        f"u_n/sigma = -rho Gf/(1 - Gf) = {sp.factor(with_filter)} {eq}: a pole at s = 0, i.e. an integral action on "
        "sigma; the generated estimator states realise exactly this transfer",
    )  # fmt: skip


def estimation_error_22_25(c):
    """(h): estimation error (22) for (21), (25) for (24), with the source's typo in (22) named."""
    W = sp.Symbol("W")  # Laplace transform of w
    gf, T = c.filt.gf, c.filt.T
    wt = sp.simplify((1 - gf) * W)  # (10), (11), (15): w~ = (1 - Gf) (rho sigma - u_n) = (1 - Gf) w
    if c.filt.order == 1:
        target = T * gf * s * W  # T Gf(s) w'
        ok = sp.simplify(wt - target) == 0
        # the source prints w~ = T w~ Gf(s): that would force (1 - T Gf) w~ = 0, i.e. w~ = 0 for every w
        literal_inconsistent = sp.simplify(1 - T * gf) != 0
        msg = (
            "w~ = (1 - Gf) w = Ts/(Ts + 1) w = T Gf(s) w' (22). Typo in the source: the last line of (22) reads "
            "'T w~ Gf(s)', with w~ where w' (dw/dt) belongs -- read literally it would force w~ = 0"
        )
        ok = ok and literal_inconsistent
        return by_proof("h", "estimation error (22)", ok, msg, "w~ differs from (22)")
    k = c.filt.k
    target = gf * (T**2 * s**2 + 2 * T * k * s) * W  # Gf (T^2 w'' + 2 T k w')
    ok = sp.simplify(wt - target) == 0
    return by_proof(
        "h", "estimation error (25)", ok,
        "w~ = (1 - Gf) w = Gf(s) (T^2 w'' + 2 T k w') (25): small when T^2 w'' + 2Tk w' is small", "w~ differs from (25)",
    )  # fmt: skip


def filter_gf(c):
    """(i): Gf strictly proper, unity DC gain, Hurwitz for every T, k > 0."""
    num, den = c.filt.num_den()
    strictly = sp.degree(num, s) < sp.degree(den, s)
    dc = sp.simplify(c.filt.gf.subs(s, 0))
    conds = hurwitz_conditions(den, s)  # positive factors dropped: empty means "always Hurwitz"
    always = all(cond.is_positive for cond in conds)
    here = all(float(cond.subs(c.values)) > 0 for cond in conds)
    ok = strictly and dc == 1 and always and here
    coeffs = ", ".join(str(x) for x in sp.Poly(den, s).all_coeffs())
    msg = (
        f"Gf = {c.filt.gf}: relative degree {sp.degree(den, s) - sp.degree(num, s)}, Gf(0) = {dc}; the Hurwitz "
        f"determinants of its denominator (coefficients {coeffs}) are positive for every T, k > 0"
    )
    return by_proof("i", "filter Gf", ok, msg, f"Gf fails: {msg}")


def pq_boundaries(c):
    """(j): the boundaries p/q = 1 and p/q = 2."""
    if c.p == c.q:
        return CheckResult(
            "j", "p/q boundaries", "warning", status="proven", message=
            "p/q = 1: sigma = e1 + e2 is a linear surface, not terminal; convergence on it is exponential",
        )  # fmt: skip
    r = sp.Rational(2 * c.q - c.p, c.q)  # exponent of |e2| in u_eq
    half = 0.5 ** float(1 / r)  # |e2| at which |e2|^r is already 1/2
    if r <= sp.Rational(1, 5):
        return CheckResult(
            "j", "p/q boundaries", "warning", status="proven", message=
            f"p/q = {c.p}/{c.q} is near 2 (p/q = 2 itself is impossible: p = 2q would be even): |e2|^({r}) in u_eq "
            f"is half its e2 = 1 value already at |e2| = {half:.2g}, a near-jump at e2 = 0 -- chattering returns",
        )  # fmt: skip
    return by_proof(
        "j", "p/q boundaries", True,
        f"1 < p/q = {c.p}/{c.q} < 2 (p/q = 2 is impossible with odd p, q): terminal surface, u_eq continuous "
        f"(|e2|^({r}) is not Lipschitz at e2 = 0, which the fixed-step Euler code tolerates)",
    )  # fmt: skip


def euler_bound_gf(filt):
    """Forward-Euler bound of Gf's own poles, derived symbolically (k <= 1 and k > 1 cases)."""
    T = filt.T
    if filt.order == 1:
        return {"any": euler_step_bound(-1 / T)}
    k = filt.k
    c = sp.Symbol("c", positive=True)  # sqrt(1 - k^2): the complex pair for k < 1
    under = sp.simplify(euler_step_bound((-k + sp.I * c) / T).subs(c, sp.sqrt(1 - k**2)))
    r = sp.Symbol("r", positive=True)  # sqrt(k^2 - 1): two real poles for k > 1; the faster one binds
    fast = euler_step_bound((-k - r) / T)  # 2T/(k + r) < 2T/(k - r), the slow pole's, as 0 < r < k
    return {"k<=1": under, "k>1": sp.simplify(fast.subs(r, sp.sqrt(k**2 - 1)))}


def _euler_structure(c) -> dict:
    """The symbolic part of (k), for every case of k: the derived bound and whether it is the
    closed form; the realised estimator's state matrix."""
    bounds = euler_bound_gf(c.filt)
    T, k = c.filt.T, c.filt.k
    closed = {"any": 2 * T} if c.filt.order == 1 else {"k<=1": 2 * k * T, "k>1": 2 * T / (k + sp.sqrt(k**2 - 1))}
    # the realised estimator with u_n = -w_hat fed back (estimator on); the classical UDE has no
    # such inner loop, its states are Gf's own
    if c.model.parts.record.estimator == "classical":
        *_, A_est = _classical_estimator(c)
    else:
        _, A_est = _realised_estimator(c)
    return {
        "cases": {case: {"derived": dumps(bounds[case]), "closed": str(closed[case]),
                         "agrees": bool(sp.simplify(bounds[case] - closed[case]) == 0)} for case in bounds},
        "A_est": dumps(sp.ImmutableMatrix(A_est)),
    }  # fmt: skip


def euler_estimator(c, structure=None):
    """(k): forward-Euler stability of the estimator filter at Ts (and of the realised estimator).
    ``structure`` is :func:`_euler_structure`'s (from the proof cache), else derived here."""
    m = c.model
    ts = m.spec.sample_time
    st = structure if structure is not None else _euler_structure(c)
    if c.filt.order == 1:
        case, label = "any", ""
    else:
        case = "k<=1" if c.values[c.filt.k] <= 1 else "k>1"
        label = f" ({case.replace('<=', ' <= ').replace('>', ' > ')})"
    derived, closed, agrees = loads(st["cases"][case]["derived"]), st["cases"][case]["closed"], st["cases"][case]["agrees"]
    bound = float(derived.subs(c.values))
    A_est = loads(st["A_est"])
    est_poles = [complex(p) for p in np.linalg.eigvals(np.array(A_est.subs(c.values), dtype=float))]
    est_bound = euler_step_bound_numeric(est_poles)
    # and the generated discrete filter itself: spectral radius of I + Ts*A of the realisation
    A = m.parts.record.realization[0]
    rad = max(abs(np.linalg.eigvals(np.eye(A.shape[0]) + ts * np.array(A.subs(c.values), dtype=float))))
    ok = agrees and ts < bound and ts < est_bound and rad < 1
    est = f"Ts < {_fmt(est_bound)} s" if math.isfinite(est_bound) else "any Ts (integrator)"
    inner = "with u_n = -w_hat fed back" if m.parts.record.estimator == "paper" else "(Gf's poles, no inner loop)"
    msg = (
        f"Gf{label}: Ts < {closed} = {_fmt(bound)} s; realised estimator {inner} (poles "
        f"{', '.join(_fmt(p.real) for p in est_poles)}): {est}; Ts = {ts:g} s, |eig(I + Ts A)| = {rad:.6f}"
    )
    if not agrees:
        msg = f"derived bound {derived} differs from the closed form {closed}"
    return by_proof("k", "forward Euler of the estimator at Ts", ok, msg,
                 data={"euler_max_Ts_filter": bound, "euler_max_Ts_estimator": est_bound})  # fmt: skip


# --------------------------------------------------------------------------- (l)
def _pq_counterpart(model):
    spec = model.spec
    gains = dict(spec.gains, p=1, q=1)
    return build_model(dataclasses.replace(spec, gains=gains))


def _loop_structure(c) -> dict:
    """The symbolic part of (l): the (p = q counterpart's) linear loop, its characteristic
    polynomial and Routh-Hurwitz conditions, and which of them hold for every positive gain."""
    m = c.model
    lin_model = m if c.p == c.q else _pq_counterpart(m)
    from ..analysis.transfer import error_jacobian

    X, J = error_jacobian(lin_model)  # at the origin: exact for p = q, where the loop is linear
    J = sp.simplify(J)
    char = sp.factor((s * sp.eye(len(X)) - J).det())
    conds = []
    for factor, _ in sp.factor_list(char, s)[1]:  # Hurwitz iff every factor is
        conds += [x for x in hurwitz_conditions(factor, s) if x not in conds]
    return {"J": dumps(sp.ImmutableMatrix(J)), "char": str(char),
            "conds": [[dumps(x), x.is_positive is True] for x in conds]}  # fmt: skip


def closed_loop_with_estimator(c, verdict=None, structure=None):
    """(l): closed-loop stability with the estimator in the loop -- analytic for p = q, measured
    otherwise.  ``structure`` is :func:`_loop_structure`'s (from the proof cache)."""
    m = c.model
    st = structure if structure is not None else _loop_structure(c)
    J, char = loads(st["J"]), st["char"]
    vals = c.values
    evaluated = [(loads(cond), float(loads(cond).subs(vals)), trivial) for cond, trivial in st["conds"]]
    nontrivial = [(cond, v) for cond, v, trivial in evaluated if not trivial]
    stable_ct = all(v > 0 for _, v, _ in evaluated)
    Jn = np.array(J.subs(vals), dtype=float)
    ts = m.spec.sample_time
    eig = np.linalg.eigvals(Jn)
    rad = float(max(abs(1 + ts * eig)))
    ts_max = euler_step_bound_numeric(eig)
    stable_dt = rad < 1.0 - 1e-12
    cond_txt = "; ".join(f"{cond} > 0: {_fmt(v)}" for cond, v in nontrivial) or "all coefficients positive"
    data = {
        "characteristic_polynomial": str(char),
        "hurwitz_conditions": [str(x) for x, _, _ in evaluated],
        "euler_max_Ts_loop": ts_max,
        "euler_spectral_radius": rad,
        "closed_loop_stable_linear": bool(stable_ct and stable_dt),
    }
    if c.p == c.q:
        ok = stable_ct and stable_dt
        msg = (
            f"p = q: the loop is linear, det(sI - A) = {char}; Routh-Hurwitz: {cond_txt}; "
            f"forward Euler at Ts: |eig| = {rad:.6f} (stable for Ts < {_fmt(ts_max)} s)"
        )
        return by_proof("l", "closed loop with the estimator", ok, msg, "UNSTABLE: " + msg, data)
    why = ("the paper's (17) assumes w_hat = w although (11) makes w_hat an integral of sigma (14)"
           if m.parts.record.estimator == "paper" else "(17) assumes w_hat = w, true only up to (1 - Gf) w")
    counterpart = f"the p = q counterpart, {char}: {cond_txt}, {'stable' if stable_ct and stable_dt else 'UNSTABLE'}"
    head = (f"p != q: no proof (the loop is nonlinear and not differentiable at e2 = 0, and {why}); "
            f"for orientation, {counterpart}")  # fmt: skip
    if callable(verdict):
        verdict = verdict()
    if verdict is None:
        return CheckResult("l", "closed loop with the estimator", "error", f"UNPROVEN: {head}; the measured battery "
                           "did not run, so closed-loop stability is neither proven nor measured", data,
                           status="unproven")  # fmt: skip
    data = dict(data, measured_holds=verdict.holds)
    if verdict.holds:
        return CheckResult("l", "closed loop with the estimator", "pass",
                           f"MEASURED: {head}; the nonlinear sampled loop holds from every [check] initial error, "
                           "see (l.sim)", data, status="measured")  # fmt: skip
    return CheckResult("l", "closed loop with the estimator", "error",
                       f"MEASURED UNSTABLE: {head}; the nonlinear sampled loop does not settle, see (l.sim)", data,
                       status="violated")  # fmt: skip
