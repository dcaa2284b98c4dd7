"""The code's boundary on the rig ([io]): sensor volts -> metres, u -> valve volts, x_d(t).

Defined once, symbolically, and printed both into the generated fixed-rate entry
(``<name>_isr.c``) and into the simulation's loop, so that the software-in-the-loop run and the
closed-loop simulation scale the signals with the same code:

    x     = (V_sensor - V_min) * stroke / (V_max - V_min) - position_offset
    V_out = clamp(valve_centre + valve_gain * u, valve_volts_min, valve_volts_max)

and the reference x_d(t) with its first two derivatives, differentiated symbolically.
"""

from __future__ import annotations

import sympy as sp

from ..ir import IoSystems, OutputField, StepIR
from ..laws.base import Param, Signal
from ..model import Input
from ..spec import Spec
from ..symbolic import Clamp
from .step import lower_system

__all__ = ["IO_PARAMS", "build_io", "reference_ir"]

IO_PARAMS = ("sensor_volts_min", "sensor_volts_max", "stroke", "position_offset", "valve_centre", "valve_gain",
             "valve_volts_min", "valve_volts_max")  # fmt: skip


def _sig(name, expr, doc):
    return Signal(name, sp.Symbol(name, real=True), expr, doc)


def reference_ir(name, reference, t) -> StepIR:
    """``<name>_ref``: x_d(t) and its first two derivatives (differentiated symbolically) at time ``t``."""
    xd = (reference, sp.diff(reference, t), sp.diff(reference, t, 2))
    sigs = [_sig("xd", xd[0], "reference x_d(t)"), _sig("xd_dot", xd[1], "dx_d/dt"), _sig("xd_ddot", xd[2], "d2x_d/dt2")]
    return lower_system(name=f"{name}_ref", dtype="double", inputs=[Input("t", t, "real", "time, s")], params=[],
                        states=[], signals=sigs, outputs=[OutputField(s.name, s.symbol, s.doc) for s in sigs],
                        constants=[], ts=sp.Symbol("Ts", positive=True))  # fmt: skip


def build_io(spec: Spec) -> IoSystems:
    """The [io] maps of ``spec`` (module docstring), each lowered to one step."""
    io = spec.io
    P = {n: sp.Symbol(f"io_{n}", real=True) for n in IO_PARAMS}
    params = [Param(f"io_{n}", P[n], getattr(io, n), f"[io] {n}") for n in IO_PARAMS]
    volts, u = sp.Symbol("volts", real=True), sp.Symbol("u", real=True)
    ts = sp.Symbol("Ts", positive=True)
    x = _sig("x_m", (volts - P["sensor_volts_min"]) * P["stroke"] / (P["sensor_volts_max"] - P["sensor_volts_min"])
             - P["position_offset"], "position in the controller's frame, m")  # fmt: skip
    pos = lower_system(name=f"{spec.name}_io_pos", dtype="double", inputs=[Input("volts", volts, "real", "sensor, V")],
                       params=params, states=[], signals=[x], outputs=[OutputField("x", x.symbol, x.doc)], constants=[],
                       ts=ts)  # fmt: skip
    v = _sig("v_out", Clamp(P["valve_centre"] + P["valve_gain"] * u, P["valve_volts_min"], P["valve_volts_max"]),
             "valve command, V (saturated)")  # fmt: skip
    valve = lower_system(name=f"{spec.name}_io_valve", dtype="double",
                         inputs=[Input("u", u, "real", "controller output")], params=params, states=[], signals=[v],
                         outputs=[OutputField("volts", v.symbol, v.doc)], constants=[], ts=ts)  # fmt: skip
    t = sp.Symbol("t", real=True)
    return IoSystems(pos, valve, reference_ir(spec.name, io.reference, t), params, x.expr, v.expr, spec.sample_time,
                     io.valve_volts_min, io.valve_volts_max, spec.differentiator is not None)  # fmt: skip
