"""Limit cycles of the p != q loop by describing functions and harmonic balance.

Decomposition.  The nominal loop (w = 0) is linear except for the real powers of ``e2`` the law
is built from: ``sig(e2)^(p/q)`` in the surface (5) and ``sig(e2)^(2 - p/q)`` in u_eq (8) (the
model's :class:`~designer.symbolic.Sig` nodes; ``sig(x)^a = sign(x)|x|^a``).  Both are odd,
memoryless power laws *of the same signal*, e2.

Approximation.  Assume ``e2 = B sin(w t)`` is sinusoidal (the double integrator and the
estimator filter the harmonics that the nonlinearities create; e1 = integral of e2 is then
sinusoidal too, of amplitude ``B/w``).  Each power law is replaced by its describing function,
the gain of its fundamental::

    N_a(B) = c(a) B^(a - 1),   c(a) = (2/sqrt(pi)) Gamma((a + 2)/2) / Gamma((a + 3)/2)

(``c(1) = 1``; the tests check ``c`` by quadrature of the Fourier integral).  With every ``Sig``
node replaced by ``N_r(B) e2`` the loop is linear with amplitude-dependent coefficients;
harmonic balance asks for ``det(j w I - J(B)) = 0``: a pair of roots of the quasi-linear
characteristic polynomial on the imaginary axis.  Scanning B and bisecting where the rightmost
root pair changes half-plane gives each predicted cycle (B, w); it is *stable* (attracts, and
is what a simulation shows) when the quasi-linear loop is unstable just below B (small
oscillations grow) and stable just above (large ones decay).

The prediction is compared with the simulated nominal loop (forward Euler at Ts, casadi, as in
check (l.sim)), started on the predicted cycle: the quasi-linear eigenvector of the root on the
axis, scaled to ``|e2| = B``, gives the initial state including the estimator's.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mpmath as mp
import numpy as np
import sympy as sp

from ..numeric.error_loop import error_loop, euler_map
from ..symbolic import Sig

#: range of the scan in the describing-function gain: B^(a-1) from 1e-8 to 1e8
BETA_DECADES = 8.0
N_SCAN = 240
DPS = 50  # working precision of the Routh arrays


def df_constant(a: float) -> float:
    """``c(a)`` of the power law ``sign(x)|x|^a``: its describing function is ``c(a) A^(a-1)``."""
    return 2.0 / math.sqrt(math.pi) * math.gamma((a + 2.0) / 2.0) / math.gamma((a + 3.0) / 2.0)


def df_gain(a: float, amplitude: float) -> float:
    """Describing function ``N(A) = c(a) A^(a-1)`` of ``sign(x)|x|^a`` at amplitude ``A``."""
    return df_constant(a) * amplitude ** (a - 1.0)


@dataclass
class Cycle:
    e2_amplitude: float  # B
    omega: float  # rad/s
    frequency_hz: float
    e1_amplitude: float  # B / omega
    stable: bool  # an attracting cycle (what a simulation settles on)

    def as_dict(self):
        return asdict(self)


class QuasiLinear:
    """The nominal loop with each power law of e2 replaced by its describing function."""

    def __init__(self, model):
        X, Xdot = error_loop(model)
        e2 = model.e2
        nodes = set()
        for ex in Xdot:
            nodes |= ex.atoms(Sig)
            if ex.has(sp.Abs) or ex.has(sp.sign):
                raise ValueError("the loop has a nonlinearity other than sig(e2)^r; no describing function here")
        self.exponents = []
        rep = {}
        gains = []
        for node in sorted(nodes, key=lambda n: float(n.args[1])):
            v, r = node.args
            if v != e2:
                raise ValueError(f"power law of {v}, not of e2: {node}")
            g = sp.Symbol(f"N{len(gains)}")
            gains.append(g)
            self.exponents.append(sp.Rational(r))
            rep[node] = g * e2
        self.X = X
        self.gains = gains
        self.linear = not gains
        Xq = [ex.xreplace(rep) for ex in Xdot]
        # exact rationals, so that the characteristic polynomial is exact in the gains
        vals = {k: sp.nsimplify(v, rational=True) for k, v in model.param_values.items()}
        J = sp.Matrix([[sp.diff(f, x) for x in X] for f in Xq]).subs(vals)
        leftover = J.free_symbols - set(gains)
        if leftover:
            raise ValueError(f"quasi-linear loop still depends on {sorted(map(str, leftover))}")
        self._J = sp.lambdify(gains, J, modules="numpy")
        s = sp.Symbol("s")
        poly = J.charpoly(s)  # Berkowitz: division-free, no simplification of the entries
        self.char_poly = poly.as_expr()
        self._coeffs = [sp.lambdify(gains, c, modules="mpmath") for c in poly.all_coeffs()]
        self.a = model.parts.record.p / model.parts.record.q

    def gains_at(self, B):
        """Describing-function gains at e2 amplitude ``B`` (mpmath numbers)."""
        B = mp.mpf(B)
        return [mp.mpf(df_constant(float(r))) * B ** (mp.mpf(r.p) / r.q - 1) for r in self.exponents]

    def J(self, B: float) -> np.ndarray:
        """The quasi-linear loop's Jacobian at e2 amplitude ``B`` (floats)."""
        return np.array(self._J(*[float(g) for g in self.gains_at(B)]), dtype=float)

    def coefficients(self, B):
        """Characteristic polynomial of the quasi-linear loop at ``B``, highest power first."""
        g = self.gains_at(B)
        return [mp.mpf(c(*g)) for c in self._coeffs]

    def unstable_roots(self, B) -> int:
        """Number of roots in the closed right half-plane, from the Routh array in 50-digit
        arithmetic: the gains span many decades, and float eigenvalues of J flip sign on roots
        close to the axis (which made up spurious cycles)."""
        return routh_rhp(self.coefficients(B))

    def axis_root(self, B) -> complex:
        """The root nearest the imaginary axis (with a non-negative imaginary part)."""
        roots = mp.polyroots(self.coefficients(B), maxsteps=400, extraprec=400)
        r = min(roots, key=lambda z: abs(mp.re(z)))
        return complex(float(mp.re(r)), abs(float(mp.im(r))))

    def amplitudes(self):
        """Scan grid of e2 amplitudes: the describing-function gain B^(a-1) over 1e-8..1e8."""
        span = min(BETA_DECADES / abs(self.a - 1.0), 300.0)
        return np.logspace(-span, span, N_SCAN)


def routh_rhp(coeffs) -> int:
    """Sign changes in the first column of the Routh array of ``coeffs`` (highest power first):
    the number of roots with a positive real part.  A zero pivot is replaced by a tiny positive
    number (the classical epsilon rule)."""
    c = [mp.mpf(x) for x in coeffs]
    n = len(c) - 1
    width = n // 2 + 1
    r0 = c[0::2] + [mp.mpf(0)] * (width - len(c[0::2]))
    r1 = c[1::2] + [mp.mpf(0)] * (width - len(c[1::2]))
    tiny = mp.mpf(10) ** (-mp.mp.dps + 5) * max(abs(x) for x in c)
    first = [r0[0]]
    a, b = r0, r1
    for _ in range(n):
        if b[0] == 0:
            b = [tiny] + b[1:]
        first.append(b[0])
        a, b = b, [(b[0] * a[j + 1] - a[0] * b[j + 1]) / b[0] for j in range(width - 1)] + [mp.mpf(0)]
    return sum(1 for x, y in zip(first, first[1:]) if (x > 0) != (y > 0))


def harmonic_balance(model) -> dict:
    """Predicted limit cycles of the nominal loop (see the module docstring).

    Returns
    -------
    dict
        ``applicable`` (False for p = q: a linear loop has no isolated cycles), ``cycles`` (list
        of :class:`Cycle` dicts, smallest amplitude first), ``scan`` (amplitudes and the number of
        unstable quasi-linear roots, for the plot), ``assumption``.
    """
    q = QuasiLinear(model)
    if q.linear:
        return {"applicable": False, "cycles": [], "scan": None,
                "reason": "p = q: the loop is linear; a linear loop has no isolated limit cycle"}  # fmt: skip
    with mp.workdps(DPS):
        Bs = q.amplitudes()
        counts = [q.unstable_roots(B) for B in Bs]
        cycles = []
        for i in range(len(Bs) - 1):
            if counts[i] == counts[i + 1]:
                continue
            lo, hi = Bs[i], Bs[i + 1]
            for _ in range(60):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if q.unstable_roots(mid) == counts[i] else (lo, mid)
            B = math.sqrt(lo * hi)
            root = q.axis_root(B)
            w = root.imag
            if w <= 1e-9 * max(1.0, abs(root)):
                continue  # a real root through zero: an equilibrium changes, not an oscillation
            # attracting when oscillations below B grow (more unstable roots) and above decay
            cycles.append(Cycle(B, w, w / (2 * math.pi), B / w, stable=bool(counts[i] > counts[i + 1])))
    return {
        "applicable": True,
        "cycles": [c.as_dict() for c in cycles],
        "scan": {"e2_amplitude": Bs.tolist(), "unstable_roots": counts},
        "characteristic_polynomial": str(q.char_poly),
        "exponents": [str(r) for r in q.exponents],
        "df_constants": [df_constant(float(r)) for r in q.exponents],
        "amplitude_range": [float(Bs[0]), float(Bs[-1])],
        "assumption": "e2 = B sin(w t); each sig(e2)^r replaced by its describing function c(r) B^(r-1)",
    }


def cycle_initial_state(model, cycle: dict) -> np.ndarray:
    """A state on the predicted cycle: the quasi-linear eigenvector at the axis crossing,
    scaled so that ``|e2| = B``; real part taken at the phase where e2 is at its peak."""
    q = QuasiLinear(model)
    B = cycle["e2_amplitude"]
    lam, V = np.linalg.eig(q.J(B))
    i = int(np.argmin(np.abs(lam - 1j * cycle["omega"])))
    v = V[:, i]
    v = v / v[1] * B  # e2 component real and equal to B (its peak)
    return np.real(v)


@dataclass
class Measured:
    kind: str  # "limit cycle", "decays", "grows", "diverges"
    e1_amplitude: float
    e2_amplitude: float
    frequency_hz: float
    omega: float

    def as_dict(self):
        return asdict(self)


def measure(e1, e2, ts, start_amplitude) -> Measured:
    """Amplitude and frequency of the last quarter of a simulated run.

    Half the peak-to-peak of e1 and e2 over the last quarter; the frequency from the mean period
    between upward zero crossings of ``e1 - mean`` (linearly interpolated).  The kind compares
    the last quarter's e1 amplitude with the third quarter's: within 10 % (and oscillating) is a
    ``limit cycle`` whatever its size, less is ``decays``, more is ``grows``; ``diverges`` on a
    non-finite value or growth beyond 1e6 times the start.
    """
    n = len(e1)
    if not (np.all(np.isfinite(e1)) and np.all(np.isfinite(e2))) or np.max(np.abs(e1)) > 1e6 * max(start_amplitude, 1e-300):
        return Measured("diverges", math.inf, math.inf, math.nan, math.nan)
    tail = slice(3 * n // 4, n)
    a1 = 0.5 * float(np.ptp(e1[tail]))
    a2 = 0.5 * float(np.ptp(e2[tail]))
    prev = 0.5 * float(np.ptp(e1[n // 2: 3 * n // 4]))
    x = e1[tail] - np.mean(e1[tail])
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if len(up) >= 2:
        tc = up + (-x[up]) / (x[up + 1] - x[up])
        freq = 1.0 / (float(np.mean(np.diff(tc))) * ts)
    else:
        freq = 0.0
    if prev > 0 and 0.9 <= a1 / prev <= 1.1 and freq > 0:
        kind = "limit cycle"
    elif prev > 0 and a1 > 1.1 * prev:
        kind = "grows"
    else:
        kind = "decays"
    return Measured(kind, a1, a2, freq, 2 * math.pi * freq)


def simulate_from(model, x0, duration):
    """The nominal loop (Euler at Ts, casadi) from the full initial state ``x0``: (e1, e2)."""
    step, ts = euler_map(model)
    n = int(round(duration / ts))
    sim = step.mapaccum("sim", n)
    traj = np.asarray(sim(np.asarray(x0, dtype=float))).reshape(len(x0), n)
    return traj[0], traj[1], ts


def compare(model, prediction: dict, duration: float) -> list:
    """Simulate the nominal loop from each predicted *stable* cycle and measure what it does."""
    out = []
    for cyc in prediction.get("cycles", []):
        if not cyc["stable"]:
            continue
        x0 = cycle_initial_state(model, cyc)
        e1, e2, ts = simulate_from(model, x0, duration)
        m = measure(e1, e2, ts, abs(cyc["e1_amplitude"]))
        entry = {"predicted": cyc, "simulated": m.as_dict(), "duration_s": duration}
        if m.kind == "limit cycle":
            entry["amplitude_error"] = cyc["e1_amplitude"] / m.e1_amplitude - 1.0
            entry["e2_amplitude_error"] = cyc["e2_amplitude"] / m.e2_amplitude - 1.0
            entry["frequency_error"] = cyc["frequency_hz"] / m.frequency_hz - 1.0 if m.frequency_hz else math.inf
        out.append(entry)
    return out


def simulate_initial_errors(model, duration) -> list:
    """The nominal loop from each of the spec's ``[check] initial_errors`` (estimator at rest),
    measured like :func:`measure` -- the runs of check (l.sim), with amplitude and frequency."""
    out = []
    step, _ = euler_map(model)
    n_states = step.size1_in(0)
    for e0 in model.spec.check.initial_errors:
        x0 = np.zeros(n_states)
        x0[0], x0[1] = e0
        e1, e2, ts = simulate_from(model, x0, duration)
        m = measure(e1, e2, ts, max(abs(e0[0]), abs(e0[1])))
        out.append({"e0": list(e0), **m.as_dict()})
    return out
