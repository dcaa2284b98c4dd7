"""Time-domain and bandwidth figures of linear systems: peaks, step overshoot, -3 dB bandwidth.

Responses are evaluated with the matrix exponential, exactly, on a time grid whose step doubles
every :data:`SEG` samples -- fine where the fast modes act, coarse where only the slow ones are
left -- and the extremum found there is refined by a bounded scalar search on the exact
response ``c expm(A t) x0``.  No ODE solver tolerance enters the numbers.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

SEG = 400  # samples per segment of the doubling time grid
SETTLE = 15.0  # horizon: this many time constants of the slowest decaying mode


def _horizon(A):
    lam = np.linalg.eigvals(A) if A.size else np.array([-1.0])
    if np.any(lam.real >= 0.0):
        return None  # not asymptotically stable: the response does not settle
    fast = max(abs(lam))
    slow = min(-lam.real)
    return 0.02 / fast, SETTLE / slow


def _time_grid(h0, t_end):
    """``SEG`` steps of h0, then SEG of 2 h0, 4 h0, ... until t_end."""
    parts, t, h = [np.zeros(1)], 0.0, h0
    while t < t_end:
        parts.append(t + h * np.arange(1, SEG + 1))
        t += SEG * h
        h *= 2.0
    return np.concatenate(parts)


def _response(A, c, x0):
    """``t -> c expm(A t) x0`` for arrays of t.

    Modal form ``sum_i (c V)_i (V^-1 x0)_i exp(lam_i t)`` when the eigenvectors are well
    conditioned (the generic case: one vectorised evaluation); otherwise the matrix
    exponential, stepped exactly (``expm(A h)`` per step size).
    """
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        left = c @ V
        right = np.linalg.solve(V, x0.astype(complex))
        w = left * right

        def y(t):
            t = np.atleast_1d(np.asarray(t, dtype=float))
            # einsum, not @: a threaded BLAS call for this small product is slow on a busy machine
            return np.real(np.einsum("ij,j->i", np.exp(np.outer(t, lam)), w))

        return y

    def y(t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty(len(t))
        cache = {}
        x, prev = np.asarray(x0, dtype=float), 0.0
        for i, ti in enumerate(t):
            h = ti - prev
            if h < 0:  # not increasing (a single refinement point): step from 0
                x, h = np.asarray(x0, dtype=float), ti
            key = round(h, 15)
            if key not in cache:
                cache[key] = sla.expm(A * h)
            x = cache[key] @ x
            prev = ti
            out[i] = c @ x
        return out

    return y


def peak(A, c, x0, signed: bool = False):
    """Largest ``|c x(t)|`` (or largest ``c x(t)`` when ``signed``) of ``x' = A x``, ``x(0) = x0``.

    Returns
    -------
    (value, time) : tuple of float
        ``(inf, nan)`` when ``A`` is not Hurwitz (the response does not settle).
    """
    A = np.asarray(A, dtype=float)
    c = np.asarray(c, dtype=float).reshape(-1)
    x0 = np.asarray(x0, dtype=float)
    hz = _horizon(A)
    if hz is None:
        return math.inf, math.nan
    ts = _time_grid(*hz)
    y = _response(A, c, x0)
    vals = y(ts)
    f = vals if signed else np.abs(vals)
    i = int(np.argmax(f))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    if hi <= lo:
        return float(f[i]), float(ts[i])

    def neg(t):
        v = float(y(t)[0])
        return -(v if signed else abs(v))

    r = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * max(hi, 1e-30)})
    if -r.fun >= f[i]:
        return float(-r.fun), float(r.x)
    return float(f[i]), float(ts[i])


def step_overshoot(sys):
    """Overshoot of a SISO system's unit-step response above its final value, as a fraction.

    ``(max y - y_inf)/|y_inf|`` (0 when the response never exceeds ``y_inf``) with the peak time;
    ``(inf, nan)`` when the system is not asymptotically stable.
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if _horizon(A) is None:
        return math.inf, math.nan
    y_inf = float(D[0, 0] - (C @ np.linalg.solve(A, B))[0, 0])
    n = A.shape[0]
    # the step input as an extra constant state: xi = (x, u), xi' = [[A, B], [0, 0]] xi
    Aa = np.block([[A, B], [np.zeros((1, n + 1))]])
    ca = np.concatenate([C[0], D[0]]) * math.copysign(1.0, y_inf)
    x0 = np.zeros(n + 1)
    x0[-1] = 1.0
    ts = _time_grid(*_horizon(A))
    resp = _response(Aa, ca, x0)
    y = resp(ts)
    i = int(np.argmax(y))
    if i == len(y) - 1 or y[i] <= abs(y_inf):
        return 0.0, math.nan
    lo, hi = ts[max(i - 1, 0)], ts[i + 1]
    r = minimize_scalar(lambda t: -float(resp(t)[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * hi})
    ymax = max(-r.fun, y[i])
    return float((ymax - abs(y_inf)) / abs(y_inf)), float(r.x)


def bandwidth(tf) -> float:
    """Half-power (-3.01 dB) bandwidth of a low-pass transfer function, rad/s.

    The first frequency where ``|G(jw)|^2 = |G(0)|^2 / 2``, from the roots of the polynomial
    ``|N(jw)|^2 - |G(0)|^2 |D(jw)|^2 / 2`` in ``w^2`` -- exact up to polynomial root-finding.
    """
    num = np.asarray(tf.num[0][0], dtype=float)
    den = np.asarray(tf.den[0][0], dtype=float)
    g0 = num[-1] / den[-1]

    def mag2(p):
        # p(jw) p(-jw) as a polynomial in x = w^2 (coefficients ascending in s)
        a = p[::-1]
        q = np.polynomial.polynomial.polymul(a, a * (-1.0) ** np.arange(len(a)))
        even = q[::2]  # only even powers of s survive; s^(2m) = (-x)^m
        return even * (-1.0) ** np.arange(len(even))

    pn, pd = mag2(num), mag2(den)
    size = max(len(pn), len(pd))
    poly = np.zeros(size)
    poly[: len(pn)] += pn
    poly[: len(pd)] -= 0.5 * g0**2 * pd
    roots = np.polynomial.polynomial.polyroots(poly)
    xs = sorted(r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and r.real > 0)
    return math.sqrt(xs[0]) if xs else math.inf
