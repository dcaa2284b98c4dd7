"""NTSMC: the nonsingular terminal sliding mode law of Section V (green in the figures).

    u = xd'' - e2^(2-beta)/beta - rho sign(sigma),   sigma = e1 + e2^beta,

with 1 < beta < 2 [34].  beta = 1.1 is not a ratio of odd integers, so e2^beta has no real value
for e2 < 0 as written; we read both powers as the signed power sign(e2)|e2|^a, the standard
NTSM reading, which makes sigma' = beta |e2|^(beta-1) (-rho sign(sigma) + w).  sign(0) = 0.
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import Sig
from .base import Gain, Law, LawParts, signal


class Ntsmc(Law):
    key = "ntsmc"
    title = "NTSMC"
    gains = (Gain("rho", "switching gain rho", unit="[x]/s^2"),
             Gain("beta", "surface exponent beta", 1.0, 2.0, "nonsingular terminal surface", unit="1"))  # fmt: skip
    defaults = {"rho": 2.0, "beta": 1.1}  # Section V

    def build(self, ctx, values):
        g = self.symbols(values)
        rho, beta = g["rho"], g["beta"]
        sigma = signal("sigma", ctx.e1 + Sig(ctx.e2, beta), "sliding variable e1 + e2^beta")
        tau = signal("tau", -Sig(ctx.e2, 2 - beta) / beta - rho * sp.sign(sigma.symbol),
                     "virtual control -e2^(2-beta)/beta - rho sign(sigma)")  # fmt: skip
        return LawParts(title=self.describe(values), params=self.params(values), signals=[sigma, tau], states=[],
                        outputs=["tau"])  # fmt: skip


LAW = Ntsmc()
