"""CFTC: the continuous finite-time law of [45], Section V (yellow in the figures).

    u = xd'' - (gamma beta)^-1 |e2|^(2-alpha) sign(e2) - k1 sigma - k2 |sigma|^p sign(sigma),
    sigma = e1 + beta |e2|^gamma sign(e2),

The text writes |e2|^(2-alpha) but lists no alpha; we take alpha = gamma, the only reading under
which the first term cancels e2 in sigma' (as (8) does for the proposed law):
sigma' = gamma beta |e2|^(gamma-1) (-k1 sigma - k2 sig(sigma)^p + w).  The paper's p is
``power`` in the spec (p is taken by the proposed law).  1 < gamma < 2, 0 < power < 1.
"""

from __future__ import annotations

from ..errors import SpecError
from ..symbolic import Sig, positive
from .base import Law, LawParts, Param, signal


class Cftc(Law):
    key = "cftc"
    title = "CFTC"
    gain_names = ("beta", "gamma", "k1", "k2", "power")
    defaults = {"beta": 1.0, "gamma": 1.9, "k1": 1.0, "k2": 30.0, "power": 0.5}  # Section V

    def parse(self, t):
        beta = t.number("beta", gt=0.0)
        gamma = t.number("gamma")
        if not 1.0 < gamma < 2.0:
            raise SpecError(t.key("gamma"), f"must satisfy 1 < gamma < 2, got {gamma!r}")
        power = t.number("power")
        if not 0.0 < power < 1.0:
            raise SpecError(t.key("power"), f"must satisfy 0 < power < 1, got {power!r}")
        return {"beta": beta, "gamma": gamma, "k1": t.number("k1", gt=0.0), "k2": t.number("k2", gt=0.0), "power": power}

    def describe(self, spec):
        g = spec.gains
        return (f"CFTC, beta = {g['beta']:g}, gamma = {g['gamma']:g}, k1 = {g['k1']:g}, k2 = {g['k2']:g}, "
                f"power = {g['power']:g}")  # fmt: skip

    def build(self, ctx):
        beta, gamma, k1, k2, power = (positive(n) for n in self.gain_names)
        sigma = signal("sigma", ctx.e1 + beta * Sig(ctx.e2, gamma), "sliding variable e1 + beta e2^gamma")
        tau = signal(
            "tau",
            -Sig(ctx.e2, 2 - gamma) / (gamma * beta) - k1 * sigma.symbol - k2 * Sig(sigma.symbol, power),
            "virtual control -(gamma beta)^-1 e2^(2-gamma) - k1 sigma - k2 sigma^power",
        )
        g = ctx.spec.gains
        return LawParts(
            title=self.describe(ctx.spec),
            params=[Param(n, s, g[n], d) for n, s, d in (
                ("beta", beta, "surface gain beta"), ("gamma", gamma, "surface exponent gamma"),
                ("k1", k1, "linear reaching gain"), ("k2", k2, "power reaching gain"),
                ("power", power, "reaching exponent (the paper's p)"))],  # fmt: skip
            signals=[sigma, tau],
            states=[],
            outputs=["tau"],
            info={},
        )

    def checks(self, model, verdict=None):
        from ..checks.others import cftc_checks

        return cftc_checks(model, verdict)


LAW = Cftc()
