"""Transfer functions of an NTSM+UDE design as python-control objects, from the symbolic model.

One source of truth: nothing here retypes a formula of the paper.  Every system is derived from
the objects the generator prints --

* ``Gf(s)`` and ``E(s) = 1 - Gf(s)`` (behind (22) and (25)) from the law's filter ``gf``;
* the estimator action ``u_n/sigma`` of (23)/(26) from the *realised* estimator states (their
  rates and ``u_n`` as the model builds them, with ``ude_enable = 1``);
* the linearised closed loop from the nominal error loop of :func:`designer.numeric.error_loop`
  (the law's ``tau`` and state rates around the double integrator (4)).

The rational functions are turned into python-control objects through sympy ``Poly``
coefficients evaluated at the spec's parameter values; state-space systems through Jacobians.

Linearisation point.  For ``p = q`` the loop is linear and the Jacobian at the origin is exact.
For ``p != q`` the law is not differentiable at ``e2 = 0`` (the origin), so the loop is
linearised at a point of the sliding motion: on ``sigma = 0`` with ``e2 = e2* > 0`` and the
estimator at rest.  That point is not an equilibrium (``e1' = e2* != 0``), so the result is a
*frozen* linearisation: it describes how small deviations are amplified while the loop passes
there, not a stability proof.  ``e2*`` is ``[analysis] operating_e2`` or, by default, the largest
``|e2|`` the sliding motion of the spec's ``[check] initial_errors`` passes through,
``max(|e1(0)|^(q/p), |e2(0)|)`` -- where the frozen slopes ``|e2|^(p/q - 1)`` of the surface are
largest.  :func:`frozen_sweep` reports how the verdict changes along the motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.linalg as sla
import sympy as sp

from ..model import Model
from ..numeric.error_loop import error_loop
from ..symbolic import Clamp, Sig
from ..symbolic.filters import s, transfer

__all__ = [
    "OUTPUTS",
    "LinearLoop",
    "SymbolicLoop",
    "error_jacobian",
    "error_tf",
    "estimator_expr",
    "estimator_matrices",
    "estimator_off_feedback",
    "estimator_ss",
    "estimator_tf",
    "filter_expr",
    "filter_ss",
    "filter_tf",
    "linear_loop",
    "operating_point",
    "rational_tf",
    "sigma0_default",
]  # fmt: skip

#: names of the linear loop's outputs (rows of :attr:`LinearLoop.out`)
OUTPUTS = ("e1", "e2", "sigma", "w_hat", "u_n", "tau")


# --------------------------------------------------------------------------- rational functions
def rational_tf(expr, values: dict) -> ct.TransferFunction:
    """A rational function of ``s`` as a python-control transfer function.

    Parameters
    ----------
    expr : sympy expression
        Rational in :data:`designer.filters.s`; other symbols are parameters.
    values : dict
        ``{symbol: number}`` for every parameter (the model's ``param_values``).

    Returns
    -------
    control.TransferFunction
        Numerator and denominator from sympy ``Poly`` coefficients at ``values``, normalised to
        a monic denominator.
    """
    num, den = sp.fraction(sp.together(sp.sympify(expr)))
    cn = [complex(sp.sympify(c).subs(values)) for c in sp.Poly(sp.expand(num), s).all_coeffs()]
    cd = [complex(sp.sympify(c).subs(values)) for c in sp.Poly(sp.expand(den), s).all_coeffs()]
    if any(abs(c.imag) > 0 for c in cn + cd):
        raise ValueError("complex coefficients")
    cn = np.array([c.real for c in cn])
    cd = np.array([c.real for c in cd])
    return ct.tf(cn / cd[0], cd / cd[0])


def filter_expr(model: Model):
    """``Gf(s)`` of the law (21) or (24), symbolic."""
    return model.parts.record.filter.gf


def filter_tf(model: Model, values=None) -> ct.TransferFunction:
    """``Gf(s)`` at the spec's values (or ``values``)."""
    return rational_tf(filter_expr(model), values or model.param_values)


def error_tf(model: Model, values=None) -> ct.TransferFunction:
    """``E(s) = 1 - Gf(s)``: ``w~ = E(s) w`` under (10), the transfer behind (22) and (25)."""
    return rational_tf(1 - filter_expr(model), values or model.param_values)


def estimator_matrices(model: Model):
    """``(A, B, C, D)`` (sympy) of the generated estimator from ``sigma`` to ``u_n``.

    Read off the realised states: their rates and ``u_n`` expanded down to ``sigma`` and the
    states, with ``ude_enable = 1`` (u_n = -w_hat fed back into the filter input, eq. (13)) and
    the saturation inactive (where a transfer function is defined; with anti-windup the input
    is tau_applied - u_eq, which is u_n while u is not saturated).
    """
    sig = model.sym("sigma")
    ude = model.sym("ude_enable")
    z = [st.symbol for st in model.states]

    def unsat(expr):
        return sp.expand(model.expand(expr, keep={sig}).replace(Clamp, lambda v, lo, hi: v).subs(ude, 1))

    rates = [unsat(st.rate) for st in model.states]
    un = unsat(model.sym("u_n"))
    A = sp.Matrix([[sp.diff(r, zi) for zi in z] for r in rates])
    B = sp.Matrix([[sp.diff(r, sig)] for r in rates])
    C = sp.Matrix([[sp.diff(un, zi) for zi in z]])
    D = sp.Matrix([[sp.diff(un, sig)]])
    # the estimator is linear in (sigma, z): the Jacobians above are the whole of it
    lin = sp.Matrix(rates) - A * sp.Matrix(z) - B * sig
    assert all(sp.expand(x) == 0 for x in lin), "estimator is not linear in sigma and its states"
    return A, B, C, D


def estimator_expr(model: Model):
    """``u_n/sigma`` of the realised estimator as a rational function of s, eq. (14)/(23)/(26)."""
    return sp.factor(transfer(*estimator_matrices(model)))


def estimator_tf(model: Model, values=None) -> ct.TransferFunction:
    """``u_n/sigma`` at the spec's values: the estimator action of (23)/(26)."""
    return rational_tf(estimator_expr(model), values or model.param_values)


def _numeric(M, values) -> np.ndarray:
    return np.array(sp.Matrix(M).subs(values).evalf(), dtype=float)


def estimator_ss(model: Model, values=None) -> ct.StateSpace:
    """The realised estimator ``sigma -> u_n`` as a continuous state-space system."""
    values = values or model.param_values
    return ct.ss(*(_numeric(M, values) for M in estimator_matrices(model)))


def filter_ss(model: Model, values=None) -> ct.StateSpace:
    """The realised filter ``Gf`` alone (input ``v = rho sigma - u_n``, output ``w_hat``)."""
    values = values or model.param_values
    return ct.ss(*(_numeric(M, values) for M in model.parts.record.realization))


# --------------------------------------------------------------------------- the linear loop
def _expm(M):
    """``expm(M)``; exactly the finite series when M is nilpotent (the double integrator (4)
    with its input: M^3 = 0), which is also much faster than Pade for large ``M``."""
    n = M.shape[0]
    P, term, acc = np.eye(n), np.eye(n), np.eye(n)
    for k in range(1, n + 1):
        term = term @ M / k
        acc = acc + term
        P = P @ M
    if not np.any(P):
        return acc
    return sla.expm(M)


@dataclass
class LinearLoop:
    """The nominal error loop linearised at one point, with the disturbance ``w`` as input.

    ``x' = A x + Bw w`` over ``x = (e1, e2, law states)``; ``out[name] @ x`` is the linearised
    output ``name`` (one of :data:`OUTPUTS`).  The plant is the double integrator (4) from
    ``tau + w`` to ``(e1, e2)``; the controller is the law, ``(e1, e2) -> tau``.
    """

    exact: bool  # p = q: the loop is linear and this is the loop itself
    e1: float  # linearisation point
    e2: float
    names: list
    A: np.ndarray
    Bw: np.ndarray
    out: dict
    ts: float
    _split: tuple = field(default=None, repr=False)

    # ---- plant / controller split at the plant input
    def split(self):
        """``(Ap, Bp, Ak, Bk, Ck, Dk)``: plant ``xp' = Ap xp + Bp tau``, controller ``z' = Ak z + Bk
        xp``, ``tau = Ck z + Dk xp`` with ``xp = (e1, e2)``."""
        if self._split is None:
            Bp = self.Bw[:2]  # w enters (4) exactly where tau does: e2' = tau + w
            dtau = self.out["tau"]
            Ap = self.A[:2, :2] - Bp @ dtau[:, :2]
            leak = self.A[:2, 2:] - Bp @ dtau[:, 2:]
            assert np.allclose(leak, 0.0), "the plant rows depend on the law's states other than through tau"
            Ak, Bk = self.A[2:, 2:], self.A[2:, :2]
            Ck, Dk = dtau[:, 2:], dtau[:, :2]
            self._split = (Ap, Bp, Ak, Bk, Ck, Dk)
        return self._split

    def plant(self) -> ct.StateSpace:
        """The double integrator (4) from tau to (e1, e2), continuous."""
        Ap, Bp, *_ = self.split()
        return ct.ss(Ap, Bp, np.eye(2), np.zeros((2, 1)))

    def controller(self) -> ct.StateSpace:
        """The linearised law with its estimator, from (e1, e2) to tau, continuous."""
        _, _, Ak, Bk, Ck, Dk = self.split()
        return ct.ss(Ak, Bk, Ck, Dk)

    def loop(self) -> ct.StateSpace:
        """Loop transfer broken at the plant input: ``L = -K P``; the loop is stable iff the
        roots of ``1 + L`` are (negative unity feedback)."""
        return -(self.controller() * self.plant())

    def controller_euler(self, ts=None) -> ct.StateSpace:
        """The controller as the generated code runs it: forward Euler at Ts, output at sample k
        from the state at k and the input at k (CONTRACT section 3)."""
        ts = ts or self.ts
        _, _, Ak, Bk, Ck, Dk = self.split()
        return ct.ss(np.eye(Ak.shape[0]) + ts * Ak, ts * Bk, Ck, Dk, ts)

    def plant_zoh(self, ts=None) -> ct.StateSpace:
        """The continuous plant seen by the sampled controller: zero-order hold at Ts (exact)."""
        ts = ts or self.ts
        return ct.sample_system(self.plant(), ts, method="zoh")

    def loop_sampled(self, delay: bool = False, ts=None) -> ct.StateSpace:
        """Sampled-data loop at Ts: ZOH plant, Euler controller; ``delay`` adds the one-sample
        computation delay ``z^-1`` (u computed at sample k is applied at k + 1)."""
        ts = ts or self.ts
        L = -(self.controller_euler(ts) * self.plant_zoh(ts))
        if delay:
            L = L * ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], ts)
        return L

    def sampled_matrix(self, ts=None, delay=False) -> np.ndarray:
        """Closed-loop state matrix of the sampled-data loop (ZOH plant, Euler controller)."""
        ts = ts or self.ts
        Ap, Bp, Ak, Bk, Ck, Dk = self.split()
        n, m = 2, Ak.shape[0]
        big = _expm(np.block([[Ap, Bp], [np.zeros((1, n + 1))]]) * ts)
        Phi, Gam = big[:n, :n], big[:n, n:]
        Kz = np.eye(m) + ts * Ak
        if not delay:
            return np.block([[Phi + Gam @ Dk, Gam @ Ck], [ts * Bk, Kz]])
        # state (xp, z, u_prev): u computed at k from (xp, z) is applied during [k+1, k+2)
        return np.block([
            [Phi, np.zeros((n, m)), Gam],
            [ts * Bk, Kz, np.zeros((m, 1))],
            [Dk, Ck, np.zeros((1, 1))],
        ])  # fmt: skip

    def euler_matrix(self, ts=None) -> np.ndarray:
        """The whole loop stepped by forward Euler at Ts (the nominal simulation's scheme)."""
        ts = ts or self.ts
        return np.eye(self.A.shape[0]) + ts * self.A

    # ---- closed-loop transfers from w
    def closed(self, output: str) -> ct.StateSpace:
        """Closed-loop transfer from the disturbance ``w`` to ``output``."""
        return ct.ss(self.A, self.Bw, self.out[output], np.zeros((1, 1)))

    def estimation_error(self) -> ct.StateSpace:
        """Closed-loop ``w~/w = 1 - w_hat/w``."""
        return ct.ss(self.A, self.Bw, -self.out["w_hat"], np.ones((1, 1)))

    def x0_sigma(self, sigma0: float) -> np.ndarray:
        """Initial deviation with ``sigma(0) = sigma0``, ``e2(0) = 0`` and the estimator at rest."""
        x0 = np.zeros(self.A.shape[0])
        x0[0] = sigma0 / self.out["sigma"][0, 0]
        return x0

    def poles(self) -> np.ndarray:
        """The closed loop's poles: the eigenvalues of :attr:`A`."""
        return np.linalg.eigvals(self.A)


class SymbolicLoop:
    """The linearised loop with the parameters (and, for p != q, the point e2*) kept symbolic,
    so that a (T, k) sweep or a sweep along the sliding motion re-evaluates it numerically
    instead of re-deriving it."""

    def __init__(self, model: Model, e2_point: float | None = None):
        rec = model.parts.record
        self.model = model
        self.exact = rec.p == rec.q
        X, Xdot = error_loop(model)
        e1, e2 = model.e1, model.e2
        if X[:2] != [e1, e2] or sp.expand(Xdot[0] - e2) != 0:
            raise ValueError("the error loop is not e1' = e2, e2' = tau + w")
        keep = {e1, e2}
        ude = model.sym("ude_enable")
        exprs = {
            "e1": e1,
            "e2": e2,
            "sigma": model.expand(model.sym("sigma"), keep=keep).subs(ude, 1),
            "w_hat": model.expand(model.sym("w_hat"), keep=keep).subs(ude, 1),
            "u_n": model.expand(model.sym("u_n"), keep=keep).subs(ude, 1),
            "tau": Xdot[1],  # e2' = tau with w = 0
        }
        point = {x: sp.S.Zero for x in X}
        self.E2 = sp.Symbol("e2_star", positive=True)
        if not self.exact:
            if e2_point is None or not e2_point > 0:
                raise ValueError("p != q: linearise at a point with e2 > 0")
            # on the sliding surface: sigma(e1*, e2*) = 0, sigma is e1 + (a function of e2)
            point[e2] = self.E2
            point[e1] = -exprs["sigma"].subs(e1, 0).subs(e2, self.E2)
        self.e2_default = float(e2_point) if not self.exact else 0.0
        self.point = point
        self.X = X
        J = _jacobian(X, Xdot).subs(point)
        rows = {k: sp.Matrix([[sp.diff(ex, x) for x in X]]).subs(point) for k, ex in exprs.items()}
        self.params = [p.symbol for p in model.params]
        args = self.params + [self.E2]
        self._fn = sp.lambdify(args, [J, point[e1]] + [rows[k] for k in OUTPUTS], modules="numpy")

    def at(self, values: dict | None = None, e2: float | None = None) -> LinearLoop:
        """The loop at ``values`` ({symbol: number}; missing ones take the spec's values) and, for
        p != q, at the point ``e2`` (default: the one given at construction)."""
        vals = dict(self.model.param_values)
        if values:
            vals.update(values)
        e2p = self.e2_default if (e2 is None or self.exact) else float(e2)
        res = self._fn(*[float(vals[p]) for p in self.params], e2p if not self.exact else 1.0)
        A = np.array(res[0], dtype=float)
        out = {k: np.array(r, dtype=float).reshape(1, -1) for k, r in zip(OUTPUTS, res[2:])}
        Bw = np.zeros((A.shape[0], 1))
        Bw[1, 0] = 1.0  # (4): e2' = tau + w
        return LinearLoop(self.exact, float(res[1]), e2p, [str(x) for x in self.X], A, Bw, out,
                          float(vals[self.model.ts]))  # fmt: skip


def sigma0_default(model: Model) -> float:
    """The largest ``|sigma(e(0))|`` over the spec's ``[check] initial_errors``."""
    m = model
    a = m.parts.record.p / m.parts.record.q
    beta = float(m.gain_record.beta)  # sigma = e1 + beta e2^(p/q)
    return max(abs(e1 + beta * np.sign(e2) * abs(e2) ** a) for e1, e2 in m.spec.check.initial_errors)


def operating_point(model: Model) -> float | None:
    """``e2*`` of the frozen linearisation (``None`` for p = q); see the module docstring."""
    rec = model.parts.record
    if rec.p == rec.q:
        return None
    given = model.spec.analysis.operating_e2
    if given is not None:
        return given
    a = rec.p / rec.q
    beta = float(model.gain_record.beta)  # on sigma = 0: |e2| = |e1/beta|^(q/p)
    return max(max(abs(e1 / beta) ** (1 / a), abs(e2)) for e1, e2 in model.spec.check.initial_errors)


def linear_loop(model: Model, e2_point: float | None = None) -> LinearLoop:
    """The linearised loop at the spec's values, at the default point unless ``e2_point``."""
    return SymbolicLoop(model, e2_point if e2_point is not None else operating_point(model)).at()


def _jacobian(X, Xdot) -> sp.Matrix:
    return sp.Matrix([[sp.diff(f, x) for x in X] for f in Xdot])


def error_jacobian(model: Model, point: dict | None = None):
    """``(X, J)``: the nominal error loop's state (:func:`designer.numeric.error_loop`) and the
    Jacobian of its rates at ``point`` (``{state: value}``; default the origin), symbolic in the
    parameters -- the whole loop where the law is linear (PID, NTSM+UDE with p = q)."""
    X, Xdot = error_loop(model)
    return X, _jacobian(X, Xdot).subs(point if point is not None else {x: 0 for x in X})


def estimator_off_feedback(model: Model) -> tuple[float, float] | None:
    """``(k_e1, k_e2)`` of ``tau = -k_e1 e1 - k_e2 e2``: the law's virtual control with the
    estimator off (``ude_enable = 0``) and every signed power of e2 read as e2 itself, at the
    spec's values -- for the NTSM+UDE law ``e2^(p/q) ~ e2^(2-p/q) ~ e2`` gives ``k_e1 = rho``,
    ``k_e2 = q/p + rho``.  None where tau is then not linear in (e1, e2) alone (a sign, a state of
    the law, a power of e1)."""
    e1, e2 = model.e1, model.e2
    tau = model.expand(model.sym("tau"), keep={e1, e2}).subs(model.sym("ude_enable"), 0)
    frozen = sp.expand(tau.replace(lambda x: isinstance(x, Sig) and x.args[0] == e2, lambda x: e2).subs(model.param_values))
    try:
        poly = sp.Poly(frozen, e1, e2)
    except sp.PolynomialError:
        return None
    if poly.total_degree() > 1 or poly.free_symbols - {e1, e2}:
        return None
    coeff = {m: c for m, c in zip(poly.monoms(), poly.coeffs())}
    if coeff.get((0, 0), 0) != 0 or not all(c.is_number for c in coeff.values()):
        return None
    return -float(coeff.get((1, 0), 0)), -float(coeff.get((0, 1), 0))
