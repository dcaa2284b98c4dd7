"""PID: the PID law of Section V (magenta in the figures).

    u = xd'' - kp e1 - ki integral(e1) - kd e2,

with the nominal compensation (2) around it.  The integral is a state advanced by forward Euler;
with [actuator] and anti_windup (default) it is held while u is saturated and integrating would
drive u further past the limit (conditional integration).
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import Positive, Select, positive
from .base import Law, LawParts, Param, State, signal


class Pid(Law):
    key = "pid"
    title = "PID"
    gain_names = ("kp", "ki", "kd")
    defaults = {"kp": 40.0, "ki": 18.0, "kd": 10.0}  # Section V

    def parse(self, t):
        return {k: t.number(k, gt=0.0) for k in self.gain_names}

    def describe(self, spec):
        g = spec.gains
        return f"PID, kp = {g['kp']:g}, ki = {g['ki']:g}, kd = {g['kd']:g}"

    def build(self, ctx):
        kp, ki, kd = (positive(n) for n in self.gain_names)
        zi = sp.Symbol("zi", real=True)
        tau = signal("tau", -kp * ctx.e1 - ki * zi - kd * ctx.e2, "virtual control -kp e1 - ki int(e1) - kd e2")
        g = ctx.spec.gains
        rate = ctx.e1
        if ctx.anti_windup:
            # conditional integration: hold the integral while u is saturated and integrating
            # would push u_raw further past the limit (d tau/dt = -ki e1, d u_raw/d tau = 1/g)
            rate = Select(Positive(-ctx.windup * ctx.g * ctx.e1), 0, ctx.e1)
        return LawParts(
            title=self.describe(ctx.spec),
            params=[Param("kp", kp, g["kp"], "proportional gain"), Param("ki", ki, g["ki"], "integral gain"),
                    Param("kd", kd, g["kd"], "derivative gain")],  # fmt: skip
            signals=[tau],
            states=[State("zi", zi, sp.S.Zero, "integral of e1", rate=rate)],
            outputs=["tau"],
            info={},
        )

    def checks(self, model, verdict=None):
        from ..checks.others import linear_loop_check

        return [linear_loop_check(model)]


LAW = Pid()
