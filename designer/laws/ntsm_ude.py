"""NTSM+UDE: the paper's continuous nonsingular terminal sliding mode law with the UDE.

Sliding surface (5) ``sigma = e1 + beta e2^(p/q)``, equivalent control (8)
``u_eq = -(q/(beta p)) e2^(2-p/q) - rho sigma``, and ``tau = u_eq + u_n`` (7) with
``u_n = -w_hat`` (13).  The surface gain ``beta`` (``[controller] beta``, default 1) goes beyond
the paper, whose surface (5) has none (beta = 1): it scales the sliding motion, e1' = -(e1/beta)^(q/p),
and so the transient the surface imposes; u_eq still cancels e2 in sigma' exactly, and the sliding
dynamics (10), rho sigma - u_n = w, do not change -- the estimator's input stays rho sigma - u_n.
Two estimators, selected by ``controller.estimator``:

``"paper"`` (default) -- eq. (11), ``w_hat = G_f(s) (rho sigma - u_n)``, realised as the filter
    G_f -- (21) or (24) -- driven by ``v = rho sigma - u_n``.  It approximates w by the sliding
    dynamics (10), which hold only on the surface; and because u_n = -w_hat feeds back into v,
    the estimator as a whole is ``w_hat = G_f/(1 - G_f) rho sigma`` (14): an integral action on
    sigma, eqs. (23) and (26).  The loop's stability then depends on (rho, T, k) -- check (l).
``"classical"`` -- the UDE of Zhong and Rees, ``w_hat = G_f(s) (e2' - tau)``: from (4),
    ``e2' - tau = w``, so ``w_hat = G_f w`` exactly and the estimation error (1 - G_f) w does not
    feed back through sigma.  It is realised without differentiating a signal: ``s G_f`` acts on
    e2 and ``-G_f`` on tau in one observable-canonical realisation (``s G_f`` is proper for both
    (21) and (24)).  tau is the virtual control the plant actually received, f + g u - xd''
    with the saturated u, so saturation cannot wind the estimate up.

Anti-windup ([actuator] anti_windup = true, the default): the paper's estimator is fed with the
u_n the plant actually received, tau_applied - u_eq (= u_n while u is not saturated), which bounds
its integral of sigma during saturation; the classical one needs nothing more.

With ``ude_enable = 0`` the applied u_n is 0 and either estimator keeps estimating (the paper's
from ``rho sigma`` alone, i.e. (11) with the u_n actually applied).

p and q are structural: they select the real-root evaluations the code is built from, so they
are compile-time constants (``<NAME>_P``, ``<NAME>_Q``), not run-time parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd

import sympy as sp

from ..errors import SpecError
from ..symbolic import Select, rpow
from ..symbolic.filters import Filter, lowpass, realize, realize_miso, s
from .base import EstimatorFilter, Gain, Law, LawParts, LawRecord, State, signal

__all__ = ["ESTIMATORS", "LAW", "MAX_PQ", "NtsmUde", "NtsmUdeGains", "NtsmUdeRecord"]

MAX_PQ = 999
ESTIMATORS = ("paper", "classical")


@dataclass(frozen=True)
class NtsmUdeGains:
    """The law's parsed gains as a record (:meth:`NtsmUde.gain_record`): ``k`` is None for the
    first-order filter (21)."""

    p: int
    q: int
    rho: float
    estimator: str
    order: int
    T: float
    k: float | None
    beta: float = 1.0


@dataclass(frozen=True)
class NtsmUdeRecord(LawRecord):
    """What the law's checks and analysis read of the built law (:attr:`LawParts.record`).

    Attributes
    ----------
    p, q : int
        The surface exponent p/q of (5), reduced (p, q odd keep the parity facts).
    rho : sympy.Symbol
        The reaching gain of (8).
    filter : designer.symbolic.filters.Filter
        G_f, (21) or (24), over the gains' symbols.
    realization : tuple
        The estimator's state-space matrices ``(A, B, C, D)`` (for the classical estimator B and D
        are the pairs of its two inputs, e2 and tau).
    z : tuple of sympy.Symbol
        The estimator's states.
    estimator : str
        ``"paper"`` (eq. (11)) or ``"classical"``.
    beta : sympy.Symbol
        The surface gain of sigma = e1 + beta e2^(p/q) (positive; the paper's (5) is beta = 1).
    """

    p: int
    q: int
    rho: sp.Symbol
    filter: Filter
    realization: tuple
    z: tuple
    estimator: str
    beta: sp.Expr = sp.S.One


class NtsmUde(Law):
    key = "ntsm_ude"
    title = "NTSM+UDE (eqs. (2), (5), (7), (8), (11), (13))"
    #: the run-time gains; p, q, the filter order and the estimator are structural (below)
    gains = (
        Gain("rho", "reaching gain rho of (8)"),
        Gain("T", "filter time constant T of G_f, s", unit="s"),
        Gain("k", "filter damping k of (24)", unit="1"),
        Gain("beta", "surface gain beta of sigma = e1 + beta e2^(p/q) (beyond the paper: its (5) is beta = 1)"),
    )
    structural = ("p", "q", "estimator", "order")
    gain_tables = (("controller",), ("controller", "filter"))
    # no legible Table 1: the compare defaults are the shipped paper example's gains (our choice)
    defaults = {"p": 5, "q": 3, "rho": 150.0, "filter": {"order": 2, "T": 0.02, "k": 2.0}}

    @property
    def gain_names(self):
        return ("p", "q", "rho", "T", "k", "estimator", "beta")

    def parse(self, t):
        p = t.integer("p", ge=1, le=MAX_PQ)
        q = t.integer("q", ge=1, le=MAX_PQ)
        if p % 2 == 0:
            raise SpecError(t.key("p"), f"must be odd (p and q odd make e2^(p/q) real), got {p}")
        if q % 2 == 0:
            raise SpecError(t.key("q"), f"must be odd (p and q odd make e2^(p/q) real), got {q}")
        if not q <= p <= 2 * q:
            raise SpecError(t.key("p"), f"p/q must satisfy 1 <= p/q <= 2, got {p}/{q} = {p / q:.4g}")
        rho = self.gains[0].parse(t)
        beta = self.gains[3].parse(t) if t.has("beta") else 1.0  # the paper's surface (5)
        estimator = t.string("estimator", "paper", choices=ESTIMATORS)
        f = t.table("filter")
        order = f.integer("order")
        if order not in (1, 2):
            raise SpecError(f.key("order"), f"must be 1 (eq. (21)) or 2 (eq. (24)), got {order}")
        T = self.gains[1].parse(f)
        k = None
        if order == 2:
            k = self.gains[2].parse(f)
        elif f.has("k"):
            raise SpecError(f.key("k"), "only a second-order filter (order = 2) has a damping k")
        f.finish()
        return {"p": p, "q": q, "rho": rho, "estimator": estimator, "order": order, "T": T, "k": k, "beta": beta}

    #: the gains that live in the ``filter`` sub-table of ``[controller]``
    filter_keys = ("order", "T", "k")

    def key_path(self, name):
        if name in self.filter_keys:
            return ("controller", "filter", name)
        return super().key_path(name)

    def to_table(self, values):
        filt = {n: values[n] for n in self.filter_keys if values.get(n) is not None}
        top = {n: values[n] for n in ("p", "q", "rho", "beta", "estimator") if values.get(n) is not None}
        return {**top, "filter": filt}

    def gain_record(self, values) -> NtsmUdeGains:
        """The parsed gains as a :class:`NtsmUdeGains`."""
        return NtsmUdeGains(**values)

    def estimator_filter(self, values) -> EstimatorFilter:
        """G_f at the spec's numbers: (21) with ``T``, or (24) with ``T`` and ``k``."""
        return EstimatorFilter(values["order"], values["T"], values.get("k"), "T", "k" if values["order"] == 2 else None)

    def symbols(self, values):
        sym = super().symbols(values)
        if values.get("order") != 2:
            del sym["k"]
        return sym

    def describe(self, g):
        filt = f"filter (21), T = {g['T']:g} s" if g["order"] == 1 else f"filter (24), T = {g['T']:g} s, k = {g['k']:g}"
        est = "" if g["estimator"] == "paper" else ", classical UDE estimator"
        beta = "" if g.get("beta", 1.0) == 1.0 else f", beta = {g['beta']:g}"
        return f"NTSM+UDE, p/q = {g['p']}/{g['q']}{beta}, rho = {g['rho']:g}, {filt}{est}"

    def configurations(self):
        base = self.default_gains()
        return [dict(base, order=o, k=(base["k"] or 1.0) if o == 2 else None, estimator=e)
                for o in (1, 2) for e in ESTIMATORS]  # fmt: skip

    def build(self, ctx, g):
        e1, e2 = ctx.e1, ctx.e2
        p, q = g["p"], g["q"]
        # reduced p/q keeps the parity facts intact (p, q odd => reduced ones odd as well)
        d = gcd(p, q)
        p, q = p // d, q // d
        sym = self.symbols(g)
        rho, T, k, beta = sym["rho"], sym["T"], sym.get("k"), sym["beta"]
        params = self.params(g)
        filt = lowpass(g["order"], T, k)
        sigma = signal("sigma", e1 + beta * rpow(e2, p, q), "sliding variable (5), with the surface gain beta")
        # -(q/(beta p)) e2^(2-p/q): cancels e2 in sigma' = e2 + beta (p/q) e2^(p/q-1) (tau + w) for every beta
        u_eq_e2 = -sp.Rational(q, p) / beta * rpow(e2, 2 * q - p, q)
        u_eq = signal("u_eq", u_eq_e2 - rho * sigma.symbol, "equivalent control (8)")
        if g["estimator"] == "paper":
            A, B, C, D = realize(filt.gf)
            z = [sp.Symbol(f"zf{i}", real=True) for i in range(A.shape[0])]
            zv = sp.Matrix(z)
            w_hat = signal("w_hat", (C * zv)[0, 0], "disturbance estimate (11): output of G_f")
            u_n = signal("u_n", Select(ctx.ude_enable, -w_hat.symbol, 0), "u_n = -w_hat (13); 0 when ude_enable = 0")
            tau = signal("tau", u_eq.symbol + u_n.symbol, "virtual control (7)")
            if ctx.anti_windup:
                # (11) with the u_n the plant actually received: tau_applied - u_eq.  Equal to u_n
                # while u is not saturated; during saturation it gives the inner loop a restoring
                # term instead of integrating sigma without bound (back-calculation anti-windup).
                # rho sigma - (tau_applied - u_eq) = (rho sigma + u_eq) - tau_applied, and by (8)
                # rho sigma + u_eq = -(q/(beta p)) e2^(2-p/q): written so, the two large terms
                # never cancel in floating point.
                v = signal("v", u_eq_e2 - ctx.tau_applied, "estimator input rho*sigma - u_n(applied) of (11)")
            else:
                v = signal("v", rho * sigma.symbol - u_n.symbol, "estimator input rho*sigma - u_n of (11)")
            rates = A * zv + B * v.symbol
            signals = [sigma, u_eq, w_hat, u_n, tau, v]
            realization = (A, B, C, D)
        else:
            A, (Be2, Btau), C, (De2, _) = realize_miso([s * filt.gf, -filt.gf])
            z = [sp.Symbol(f"zf{i}", real=True) for i in range(A.shape[0])]
            zv = sp.Matrix(z)
            w_hat = signal("w_hat", (C * zv)[0, 0] + De2 * e2, "disturbance estimate Gf(s)(e2' - tau) (classical UDE)")
            u_n = signal("u_n", Select(ctx.ude_enable, -w_hat.symbol, 0), "u_n = -w_hat; 0 when ude_enable = 0")
            tau = signal("tau", u_eq.symbol + u_n.symbol, "virtual control (7)")
            # tau as the plant received it: with saturation the estimate stays Gf w (no windup)
            tau_in = ctx.tau_applied if ctx.saturates else tau.symbol
            rates = A * zv + Be2 * e2 + Btau * tau_in
            signals = [sigma, u_eq, w_hat, u_n, tau]
            realization = (A, (Be2, Btau), C, (De2, 0))
        n = len(z)
        docs = ["estimator state"] * n
        if g["estimator"] == "paper":
            docs = ["G_f state: w_hat"] + [f"G_f state: d^{i}/dt^{i} w_hat".replace("d^1/dt^1", "d/dt") for i in range(1, n)]
        states = [State(f"zf{i}", z[i], sp.S.Zero, docs[i], rate=rates[i]) for i in range(n)]
        return LawParts(
            title=self.describe(g),
            params=params,
            signals=signals,
            states=states,
            outputs=["u_eq", "u_n", "tau"],
            constants={"P": g["p"], "Q": g["q"]},
            record=NtsmUdeRecord(p, q, rho, filt, realization, tuple(z), g["estimator"], beta),
        )


LAW = NtsmUde()
