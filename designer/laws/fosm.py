"""FOSM: the first-order sliding mode law of Section V (red in the figures).

    u = -beta e2 + xd'' - rho sign(sigma),   sigma = e1 + e2,

with the nominal compensation (2) around it (tau = -beta e2 - rho sign(sigma)); sign(0) = 0.
With beta = 1, sigma' = -rho sign(sigma) + w: sliding needs rho > D = sup|w| [43].
"""

from __future__ import annotations

import sympy as sp

from .base import Gain, Law, LawParts, signal


class Fosm(Law):
    key = "fosm"
    title = "FOSM"
    # tau is an acceleration: rho is one, beta a rate (1/s) on the velocity error e2
    gains = (Gain("rho", "switching gain rho", unit="[x]/s^2"), Gain("beta", "gain beta on e2", unit="1/s"))
    defaults = {"rho": 2.0, "beta": 1.0}  # Section V

    def build(self, ctx, values):
        g = self.symbols(values)
        rho, beta = g["rho"], g["beta"]
        sigma = signal("sigma", ctx.e1 + ctx.e2, "sliding variable e1 + e2")
        tau = signal("tau", -beta * ctx.e2 - rho * sp.sign(sigma.symbol), "virtual control -beta e2 - rho sign(sigma)")
        return LawParts(title=self.describe(values), params=self.params(values), signals=[sigma, tau], states=[],
                        outputs=["tau"])  # fmt: skip


LAW = Fosm()
