"""The velocity estimators of a ``[differentiator]``, defined symbolically like the laws.

With only the position measured (the rig), the law's velocity is an estimate; the model puts
the estimator in front of the law (:func:`designer.model.build_model`) and its states, signals
and parameters are generated, lowered and verified like every other.  Two kinds
(``[differentiator] kind``), with the same states (``zd0``, ``zd1``, the first-sample flag
``zd_first``) and signals (``zd_err`` = z0 - x, the estimate ``y_hat`` = z1):

* ``"levant"``: Levant's first-order robust exact differentiator (:func:`levant`);
* ``"high_gain"``: Khalil's linear high-gain observer (:func:`high_gain`).
"""

from __future__ import annotations

import math

import sympy as sp

from ..symbolic import Select, Sig
from .base import Param, State, signal

__all__ = ["levant", "high_gain", "build", "names", "KINDS", "KEYS", "TUNED", "high_gain_euler", "levant_error_bound",
           "tuned_floor"]  # fmt: skip

#: ``[differentiator] kind`` -> its keys with their defaults (None: required)
KEYS = {
    "levant": {"L": None, "lambda1": 1.5, "lambda0": 1.1},
    "high_gain": {"eps": None, "alpha1": 2.0, "alpha2": 1.0},
}
KINDS = tuple(KEYS)
#: ``[differentiator] kind`` -> the key ``designer tune`` searches: the one that sets the
#: estimator's speed (Levant's bound L of |x''|, the observer's time scale eps); the gain pairs
#: (lambda1, lambda0), (alpha1, alpha2) are the standard choices and stay as written
TUNED = {"levant": "L", "high_gain": "eps"}


def _common(x):
    z0, z1 = sp.Symbol("zd0", real=True), sp.Symbol("zd1", real=True)
    first = sp.Symbol("zd_first", real=True)
    err = signal("zd_err", Select(first, 0, z0 - x), "differentiator error z0 - x (0 on the first sample)")
    return z0, z1, first, err


def _states(x, z0, z1, first, z0_rate, z1_rate):
    ts = sp.Symbol("Ts", positive=True)
    return [
        State("zd0", z0, sp.S.Zero, "differentiator: position estimate z0",
              next=Select(first, x, z0 + ts * z0_rate)),
        State("zd1", z1, sp.S.Zero, "differentiator: velocity estimate z1", next=Select(first, 0, z1 + ts * z1_rate)),
        State("zd_first", first, sp.S.One, "1 until the first sample has initialised z0", next=sp.S.Zero),
    ]  # fmt: skip


def levant(L: float, lambda1: float, lambda0: float, x: sp.Symbol):
    """Levant's robust exact differentiator, first order, defined symbolically like the laws:

        z0' = -lambda1 L^(1/2) |z0 - x|^(1/2) sign(z0 - x) + z1,   z1' = -lambda0 L sign(z0 - x)

    z1 is the velocity estimate y_hat.  It is exact after a finite time for |x''| <= L; forward
    Euler at Ts leaves z1 within about lambda0 L Ts of x'.  A first-sample flag starts z0 at the
    measured x (and z1 at 0), so the estimate does not begin with a jump from z0 = 0.

    A. Levant, "Robust exact differentiation via sliding mode technique", Automatica 34(3),
    379-384, 1998; the accuracies with noise and sampling: A. Levant, "Higher-order sliding
    modes, differentiation and output-feedback control", Int. J. Control 76(9-10), 924-941, 2003.
    """
    Ls = sp.Symbol("dif_L", positive=True)
    l1, l0 = sp.Symbol("dif_lambda1", positive=True), sp.Symbol("dif_lambda0", positive=True)
    z0, z1, first, err = _common(x)
    z0_rate = -l1 * sp.sqrt(Ls) * Sig(err.symbol, sp.Rational(1, 2)) + z1
    z1_rate = -l0 * Ls * sp.sign(err.symbol)
    states = _states(x, z0, z1, first, z0_rate, z1_rate)
    params = [
        Param("dif_L", Ls, L, "differentiator: bound L of |x''|, m/s^2"),
        Param("dif_lambda1", l1, lambda1, "differentiator gain lambda1"),
        Param("dif_lambda0", l0, lambda0, "differentiator gain lambda0"),
    ]
    y_hat = signal("y_hat", Select(first, 0, z1), "velocity estimate of the differentiator")
    return states, params, [err, y_hat]


def high_gain(eps: float, alpha1: float, alpha2: float, x: sp.Symbol):
    """Khalil's linear high-gain observer of the double integrator, defined symbolically:

        z0' = z1 - (alpha1/eps) (z0 - x),   z1' = -(alpha2/eps^2) (z0 - x)

    discretised by forward Euler at Ts like every state.  The estimation error has the poles
    mu/eps, mu the roots of mu^2 + alpha1 mu + alpha2 (Hurwitz for alpha1, alpha2 > 0; the
    defaults 2, 1 give a double pole at -1/eps); the spec loader refuses an eps whose Euler step
    is not stable (:func:`high_gain_euler`).  For x'' = a constant the sampled estimate settles
    at z1 - x' = a (Ts/2 - alpha1 eps/alpha2) (the continuous observer's lag alpha1 eps a/alpha2);
    white noise of variance s^2 per sample reaches z1 with the variance of the observer's impulse
    response times s^2, about s^2 Ts alpha2^2/(2 alpha1 eps^3).  The first sample starts z0 at x
    and z1 at 0, as Levant's does (this also removes the peaking of a z0 started at 0).

    H. K. Khalil and L. Praly, "High-gain observers in nonlinear feedback control", Int. J.
    Robust Nonlinear Control 24(6), 993-1015, 2014; A. M. Dabroom and H. K. Khalil, "Discrete-time
    implementation of high-gain observers for numerical differentiation", Int. J. Control 72(17),
    1523-1537, 1999.
    """
    es = sp.Symbol("dif_eps", positive=True)
    a1, a2 = sp.Symbol("dif_alpha1", positive=True), sp.Symbol("dif_alpha2", positive=True)
    z0, z1, first, err = _common(x)
    z0_rate = z1 - a1 / es * err.symbol
    z1_rate = -a2 / es**2 * err.symbol
    states = _states(x, z0, z1, first, z0_rate, z1_rate)
    params = [
        Param("dif_eps", es, eps, "high-gain observer: time scale eps (poles at mu/eps), s"),
        Param("dif_alpha1", a1, alpha1, "high-gain observer gain alpha1"),
        Param("dif_alpha2", a2, alpha2, "high-gain observer gain alpha2"),
    ]
    y_hat = signal("y_hat", Select(first, 0, z1), "velocity estimate of the high-gain observer")
    return states, params, [err, y_hat]


_BUILDERS = {"levant": lambda v, x: levant(v["L"], v["lambda1"], v["lambda0"], x),
             "high_gain": lambda v, x: high_gain(v["eps"], v["alpha1"], v["alpha2"], x)}  # fmt: skip


def build(kind: str, values: dict, x: sp.Symbol):
    """``(states, params, signals)`` of the estimator ``kind`` with the parameter ``values``
    (the keys of :data:`KEYS`); the last signal is ``y_hat``."""
    return _BUILDERS[kind](values, x)


def names() -> frozenset:
    """Every name a differentiator of any kind brings into the generated step (derived from the
    definitions)."""
    x = sp.Symbol("x", real=True)
    out = set()
    for kind, keys in KEYS.items():
        states, params, signals = build(kind, {k: 1.0 for k in keys}, x)
        out |= {v.name for v in (*states, *params, *signals)}
    return frozenset(out)


def high_gain_euler(ts: float, eps: float, alpha1: float, alpha2: float) -> tuple[float, float]:
    """``(radius, eps_min)``: the spectral radius of the observer's forward-Euler error map at
    ``ts`` (stable below 1) and the smallest eps for which it is below 1.

    The error map is I + Ts A with A's eigenvalues mu/eps; |1 + r mu| < 1 (r = Ts/eps) holds for
    r < 2 (-Re mu)/|mu|^2, for each root mu of mu^2 + alpha1 mu + alpha2."""
    disc = complex(alpha1 * alpha1 - 4.0 * alpha2) ** 0.5
    roots = ((-alpha1 + disc) / 2.0, (-alpha1 - disc) / 2.0)
    r = ts / eps
    radius = max(abs(1.0 + r * mu) for mu in roots)
    r_max = min(2.0 * (-mu.real) / (abs(mu) ** 2) for mu in roots)
    return radius, ts / r_max


def levant_error_bound(L: float, noise: float, ts: float, lambda1: float = 1.5, lambda0: float = 1.1) -> float:
    """Levant's asymptotic accuracy of z1, with the constants of order one taken as 1:

        |z1 - x'| <~ lambda1 sqrt(L eps) + lambda0 L Ts

    for measurement noise of magnitude ``noise`` (eps) and sampling at Ts, valid while |x''| <= L
    (Levant 2003 gives the orders eps^(1/2) and Ts, not the constants).  Both terms grow with L,
    so the bound is smallest at the smallest admissible L."""
    return lambda1 * math.sqrt(L * noise) + lambda0 * L * ts


def tuned_floor(kind: str, values: dict, ts: float) -> float:
    """The value of the :data:`TUNED` key below which the estimator's forward-Euler step at ``ts``
    is not stable: the high-gain observer's eps_min (:func:`high_gain_euler`); 0 for Levant's L."""
    if kind == "high_gain":
        return high_gain_euler(ts, values["eps"], values["alpha1"], values["alpha2"])[1]
    return 0.0
