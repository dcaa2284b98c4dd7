"""FOSM: the first-order sliding mode law of Section V (red in the figures).

    u = -beta e2 + xd'' - rho sign(sigma),   sigma = e1 + e2,

with the nominal compensation (2) around it (tau = -beta e2 - rho sign(sigma)); sign(0) = 0.
With beta = 1, sigma' = -rho sign(sigma) + w: sliding needs rho > D = sup|w| [43].
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import positive
from .base import Law, LawParts, Param, signal


class Fosm(Law):
    key = "fosm"
    title = "FOSM"
    gain_names = ("rho", "beta")
    defaults = {"rho": 2.0, "beta": 1.0}  # Section V

    def parse(self, t):
        return {"rho": t.number("rho", gt=0.0), "beta": t.number("beta", gt=0.0)}

    def describe(self, spec):
        return f"FOSM, rho = {spec.gains['rho']:g}, beta = {spec.gains['beta']:g}"

    def build(self, ctx):
        rho, beta = positive("rho"), positive("beta")
        sigma = signal("sigma", ctx.e1 + ctx.e2, "sliding variable e1 + e2")
        tau = signal("tau", -beta * ctx.e2 - rho * sp.sign(sigma.symbol), "virtual control -beta e2 - rho sign(sigma)")
        g = ctx.spec.gains
        return LawParts(
            title=self.describe(ctx.spec),
            params=[Param("rho", rho, g["rho"], "switching gain rho"), Param("beta", beta, g["beta"], "gain beta on e2")],
            signals=[sigma, tau],
            states=[],
            outputs=["tau"],
            info={"rho": rho, "beta": beta},
        )

    def checks(self, model, verdict=None):
        from ..checks.others import fosm_checks

        return fosm_checks(model, verdict)


LAW = Fosm()
