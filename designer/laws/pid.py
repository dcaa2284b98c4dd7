"""PID: the PID law of Section V (magenta in the figures).

    u = xd'' - kp e1 - ki integral(e1) - kd e2,

with the nominal compensation (2) around it.  The integral is a state advanced by forward Euler;
with [actuator] and anti_windup (default) it is held while u is saturated and integrating would
drive u further past the limit (conditional integration).
"""

from __future__ import annotations

import sympy as sp

from ..symbolic import Positive, Select
from .base import Gain, Law, LawParts, State, signal


class Pid(Law):
    key = "pid"
    title = "PID"
    # on tau, an acceleration: kp e1, ki int(e1), kd e2 are each [x]/s^2, whatever [x] is
    gains = (Gain("kp", "proportional gain", unit="1/s^2"), Gain("ki", "integral gain", unit="1/s^3"),
             Gain("kd", "derivative gain", unit="1/s"))  # fmt: skip
    defaults = {"kp": 40.0, "ki": 18.0, "kd": 10.0}  # Section V

    def build(self, ctx, values):
        g = self.symbols(values)
        kp, ki, kd = g["kp"], g["ki"], g["kd"]
        zi = sp.Symbol("zi", real=True)
        tau = signal("tau", -kp * ctx.e1 - ki * zi - kd * ctx.e2, "virtual control -kp e1 - ki int(e1) - kd e2")
        rate = ctx.e1
        if ctx.anti_windup:
            # conditional integration: hold the integral while u is saturated and integrating
            # would push u_raw further past the limit (d tau/dt = -ki e1, d u_raw/d tau = 1/g)
            rate = Select(Positive(-ctx.windup * ctx.g * ctx.e1), 0, ctx.e1)
        return LawParts(title=self.describe(values), params=self.params(values), signals=[tau],
                        states=[State("zi", zi, sp.S.Zero, "integral of e1", rate=rate)], outputs=["tau"])  # fmt: skip


LAW = Pid()
