"""NTSMC: the nonsingular terminal sliding mode law of Section V (green in the figures).

    u = xd'' - e2^(2-beta)/beta - rho sign(sigma),   sigma = e1 + e2^beta,

with 1 < beta < 2 [34].  beta = 1.1 is not a ratio of odd integers, so e2^beta has no real value
for e2 < 0 as written; we read both powers as the signed power sign(e2)|e2|^a, the standard
NTSM reading, which makes sigma' = beta |e2|^(beta-1) (-rho sign(sigma) + w).  sign(0) = 0.
"""

from __future__ import annotations

import sympy as sp

from ..errors import SpecError
from ..symbolic import Sig, positive
from .base import Law, LawParts, Param, signal


class Ntsmc(Law):
    key = "ntsmc"
    title = "NTSMC"
    gain_names = ("rho", "beta")
    defaults = {"rho": 2.0, "beta": 1.1}  # Section V

    def parse(self, t):
        rho = t.number("rho", gt=0.0)
        beta = t.number("beta")
        if not 1.0 < beta < 2.0:
            raise SpecError(t.key("beta"), f"must satisfy 1 < beta < 2 (nonsingular terminal surface), got {beta!r}")
        return {"rho": rho, "beta": beta}

    def describe(self, spec):
        return f"NTSMC, rho = {spec.gains['rho']:g}, beta = {spec.gains['beta']:g}"

    def build(self, ctx):
        rho, beta = positive("rho"), positive("beta")
        sigma = signal("sigma", ctx.e1 + Sig(ctx.e2, beta), "sliding variable e1 + e2^beta")
        tau = signal("tau", -Sig(ctx.e2, 2 - beta) / beta - rho * sp.sign(sigma.symbol),
                     "virtual control -e2^(2-beta)/beta - rho sign(sigma)")  # fmt: skip
        g = ctx.spec.gains
        return LawParts(
            title=self.describe(ctx.spec),
            params=[Param("rho", rho, g["rho"], "switching gain rho"), Param("beta", beta, g["beta"], "surface exponent beta")],
            signals=[sigma, tau],
            states=[],
            outputs=["tau"],
            info={"rho": rho, "beta": beta},
        )

    def checks(self, model, verdict=None):
        from ..checks.others import ntsmc_checks

        return ntsmc_checks(model, verdict)


LAW = Ntsmc()
