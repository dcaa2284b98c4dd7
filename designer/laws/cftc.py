"""CFTC: the continuous finite-time law of [45], Section V (yellow in the figures).

    u = xd'' - (gamma beta)^-1 |e2|^(2-alpha) sign(e2) - k1 sigma - k2 |sigma|^p sign(sigma),
    sigma = e1 + beta |e2|^gamma sign(e2),

The text writes |e2|^(2-alpha) but lists no alpha; we take alpha = gamma, the only reading under
which the first term cancels e2 in sigma' (as (8) does for the proposed law):
sigma' = gamma beta |e2|^(gamma-1) (-k1 sigma - k2 sig(sigma)^p + w).  The paper's p is
``power`` in the spec (p is taken by the proposed law).  1 < gamma < 2, 0 < power < 1.
"""

from __future__ import annotations

from ..symbolic import Sig
from .base import Gain, Law, LawParts, signal


class Cftc(Law):
    key = "cftc"
    title = "CFTC"
    gains = (
        Gain("beta", "surface gain beta"),
        Gain("gamma", "surface exponent gamma", 1.0, 2.0, unit="1"),
        Gain("k1", "linear reaching gain"),
        Gain("k2", "power reaching gain"),
        Gain("power", "reaching exponent (the paper's p)", 0.0, 1.0, unit="1"),
    )
    defaults = {"beta": 1.0, "gamma": 1.9, "k1": 1.0, "k2": 30.0, "power": 0.5}  # Section V

    def build(self, ctx, values):
        g = self.symbols(values)
        beta, gamma, k1, k2, power = (g[n] for n in self.gain_names)
        sigma = signal("sigma", ctx.e1 + beta * Sig(ctx.e2, gamma), "sliding variable e1 + beta e2^gamma")
        tau = signal(
            "tau",
            -Sig(ctx.e2, 2 - gamma) / (gamma * beta) - k1 * sigma.symbol - k2 * Sig(sigma.symbol, power),
            "virtual control -(gamma beta)^-1 e2^(2-gamma) - k1 sigma - k2 sigma^power",
        )
        return LawParts(title=self.describe(values), params=self.params(values), signals=[sigma, tau], states=[],
                        outputs=["tau"])  # fmt: skip


LAW = Cftc()
