"""FTSMC: the finite-time law with a disturbance compensator of [44], Section V (cyan).

    u = xd'' - mu |e2|^alpha sign(e2) - lam |e1|^(alpha/(2-alpha)) sign(e1) - s/(h s + 1) z,
    z = y - integral(u) dt,

(the paper's gain "w" is ``lam`` here, to keep w for the disturbance).  Our reading, documented:

* "integral(u)" is the integral of what the nominal model says accelerates the plant, f + g u
  with the *applied* (saturated) u; for the double integrator (27) that is literally integral(u).
  Then z' = y' - (f + g u) = w: z integrates the disturbance.
* s/(h s + 1) z is realised without a derivative: a low-pass state zd' = (z - zd)/h gives
  s/(hs+1) z = (z - zd)/h =: w_hat, so w_hat = w/(h s + 1), an estimate of w with time constant h.
  Both states start at 0, so y(0) != 0 gives an initial w_hat = y(0)/h.
* ``ude_enable = 0`` switches the compensation off (u_n = 0) as for the proposed law.
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import Select, Sig
from .base import EstimatorFilter, Gain, Law, LawParts, State, signal


class Ftsmc(Law):
    key = "ftsmc"
    title = "FTSMC"
    gains = (
        Gain("mu", "gain on e2"),
        Gain("alpha", "exponent alpha", 0.0, 1.0, "finite-time homogeneity", unit="1"),
        Gain("lam", "gain on e1 (the paper's w)"),
        Gain("h", "compensator filter time constant, s", unit="s"),
    )
    defaults = {"mu": 1.5, "alpha": 0.2, "lam": 2.0, "h": 0.01}  # Section V

    def build(self, ctx, values):
        g = self.symbols(values)
        mu, alpha, lam, h = (g[n] for n in self.gain_names)
        zi, zd = sp.Symbol("zi", real=True), sp.Symbol("zd", real=True)
        z = signal("z", ctx.y - zi, "z = y - integral(f + g u) dt: integrates w")
        w_hat = signal("w_hat", (z.symbol - zd) / h, "disturbance estimate s/(h s + 1) z")
        u_n = signal("u_n", Select(ctx.ude_enable, -w_hat.symbol, 0), "compensation -w_hat; 0 when ude_enable = 0")
        tau = signal(
            "tau",
            -mu * Sig(ctx.e2, alpha) - lam * Sig(ctx.e1, alpha / (2 - alpha)) + u_n.symbol,
            "virtual control -mu e2^alpha - lam e1^(alpha/(2-alpha)) + u_n",
        )
        return LawParts(
            title=self.describe(values),
            params=self.params(values),
            signals=[z, w_hat, u_n, tau],
            states=[
                State("zi", zi, sp.S.Zero, "integral of f + g u", rate=ctx.nominal_acceleration),
                State("zd", zd, sp.S.Zero, "low-pass of z", rate=(z.symbol - zd) / h),
            ],
            outputs=["u_n", "tau"],
        )

    def estimator_filter(self, values):
        """The compensator's low-pass: w_hat = w/(h s + 1), a first-order filter of time constant h."""
        return EstimatorFilter(1, values["h"], None, "h")


LAW = Ftsmc()
