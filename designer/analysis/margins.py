"""Frequency responses and stability margins of SISO loops, continuous or sampled.

python-control's ``stability_margins`` goes through polynomial (transfer-function) forms; at
the rig's Ts = 1e-4 s every discrete pole sits within 1e-2 of z = 1 and those forms are badly
conditioned (it warns and falls back).  Here the response is evaluated from the state-space
form, ``C (jw I - A)^-1 B + D`` (or at ``z = exp(jw Ts)``), by linear solves, and crossings are
located on a dense logarithmic grid and refined with Brent's method.  The tests compare the
result with python-control on well-conditioned continuous loops and with closed forms.

Definitions (negative unity feedback around ``L``: the closed loop is stable iff the roots of
``1 + L`` are):

gain margins
    Every phase crossover ``w_pc`` (``L(j w_pc)`` real and negative) gives the gain factor
    ``kappa = 1/|L(j w_pc)|`` at which a closed-loop pole reaches the stability boundary.  With a
    stable nominal loop the gains that keep it stable form the interval ``(lower, upper)``: the
    nearest such factors below and above 1 (``lower = 0`` and ``upper = inf`` when there is
    none).  A loop with integrators is typically *conditionally* stable: ``lower > 0`` says it
    goes unstable when its gain *drops* by that factor.  ``gain_margin`` is whichever of the two
    is nearer to 1 in dB, ``gain_margin_db`` that distance.
phase margin
    ``180 deg + arg L(j w_c)`` at the gain crossover ``|L(j w_c)| = 1``; the smallest one when
    there are several.
delay margin
    The smallest extra pure delay ``tau`` that puts a gain crossover onto -1:
    ``min_c PM_c / w_c`` (with ``PM_c`` taken in ``[0, 2 pi)``).  For a sampled loop it is in
    seconds, a fraction of a sample being allowed.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

N_GRID = 3000


def _abcd(sys):
    return (np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float),
            np.asarray(sys.C, dtype=float), np.asarray(sys.D, dtype=float))  # fmt: skip


def freqresp(sys, omega) -> np.ndarray:
    """Complex response of a SISO state-space system at the angular frequencies ``omega``.

    Continuous systems at ``s = j omega``; discrete ones (``sys.dt > 0``) at
    ``z = exp(j omega dt)``.
    """
    A, B, C, D = _abcd(sys)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    dt = sys.dt if sys.dt not in (None, 0, True) else 0
    lam = np.exp(1j * omega * dt) if dt else 1j * omega
    n = A.shape[0]
    if n == 0:
        return np.full(omega.shape, D[0, 0], dtype=complex)
    M = lam[:, None, None] * np.eye(n)[None] - A[None]
    rhs = np.broadcast_to(B.astype(complex), (len(omega), n, 1))
    x = np.linalg.solve(M, rhs)
    return (C.astype(complex) @ x)[:, 0, 0] + D[0, 0]


def frequency_grid(sys, n=N_GRID) -> np.ndarray:
    """A logarithmic grid covering the system's dynamics (up to Nyquist for a sampled one)."""
    A = np.asarray(sys.A, dtype=float)
    dt = sys.dt if sys.dt not in (None, 0, True) else 0
    if dt:
        with np.errstate(divide="ignore", invalid="ignore"):  # a pole at z = 0 (a pure delay)
            lam = np.log(np.linalg.eigvals(A).astype(complex)) / dt if A.size else np.array([])
    else:
        lam = np.linalg.eigvals(A) if A.size else np.array([])
    mags = np.abs(lam[np.isfinite(lam)])
    mags = mags[mags > 1e-9]
    lo = (mags.min() if mags.size else 1.0) * 1e-3
    hi = (mags.max() if mags.size else 1.0) * 1e3
    if dt:
        hi = math.pi / dt
        lo = min(lo, hi * 1e-6)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def _crossings(f, grid):
    """Refined roots of the real function ``f(omega)`` between sign changes on ``grid``."""
    vals = f(grid)
    out = []
    for i in range(len(grid) - 1):
        a, b = vals[i], vals[i + 1]
        if not (np.isfinite(a) and np.isfinite(b)):
            continue
        if a == 0.0:
            out.append(grid[i])
        elif a * b < 0.0:
            g = lambda lw: float(f(np.array([math.exp(lw)]))[0])  # noqa: E731 -- log-frequency
            lo, hi = math.log(grid[i]), math.log(grid[i + 1])
            ga, gb = g(lo), g(hi)
            if not ga * gb < 0.0:  # exp(log(w)) is not w to the last bit: the root sits on a grid point
                out.append(grid[i] if abs(ga) <= abs(gb) else grid[i + 1])
                continue
            out.append(math.exp(brentq(g, lo, hi, xtol=1e-13)))
    return out


def margins(L, omega=None) -> dict:
    """Gain, phase and delay margins of the loop ``L`` (see the module docstring).

    Parameters
    ----------
    L : control.StateSpace
        SISO loop transfer, continuous or discrete.
    omega : array, optional
        Frequency grid to search (rad/s); default :func:`frequency_grid`.

    Returns
    -------
    dict
        ``gain_margin``, ``gain_margin_db``, ``gain_margin_lower``, ``gain_margin_upper``,
        ``phase_margin_deg``, ``crossover_rad_s``, ``delay_margin_s``, ``phase_crossovers_rad_s``
        and ``gain_crossovers_rad_s``; ``math.inf`` where a margin is unbounded.
    """
    grid = frequency_grid(L) if omega is None else np.asarray(omega, dtype=float)

    def resp(w):
        return freqresp(L, w)

    # phase crossovers: Im L = 0 with Re L < 0
    pcs = [w for w in _crossings(lambda w: resp(w).imag, grid) if resp(w)[0].real < 0]
    dt = L.dt if L.dt not in (None, 0, True) else 0
    if dt:  # z = -1 at the Nyquist frequency: L is real there
        wn = math.pi / dt
        if resp(wn)[0].real < 0 and all(abs(w - wn) > 1e-9 * wn for w in pcs):
            pcs.append(wn)
    kappas = [1.0 / abs(resp(w)[0]) for w in pcs]
    upper = min((k for k in kappas if k > 1.0), default=math.inf)
    lower = max((k for k in kappas if k < 1.0), default=0.0)
    d_up = 20 * math.log10(upper) if math.isfinite(upper) else math.inf
    d_lo = -20 * math.log10(lower) if lower > 0 else math.inf
    gm, gm_db = (upper, d_up) if d_up <= d_lo else (lower, d_lo)
    # gain crossovers
    gcs = _crossings(lambda w: np.abs(resp(w)) - 1.0, grid)
    pm, wc, dm = math.inf, math.nan, math.inf
    for w in gcs:
        ph = math.degrees(np.angle(resp(w)[0]))
        pm_w = ph + 180.0
        pm_w = pm_w - 360.0 if pm_w > 180.0 else pm_w
        if pm_w < pm:
            pm, wc = pm_w, w
        dm = min(dm, math.radians(pm_w % 360.0) / w)
    return {
        "gain_margin": gm,
        "gain_margin_db": gm_db,
        "gain_margin_lower": lower,
        "gain_margin_upper": upper,
        "phase_margin_deg": pm,
        "crossover_rad_s": wc,
        "delay_margin_s": dm,
        "phase_crossovers_rad_s": pcs,
        "gain_crossovers_rad_s": gcs,
    }
