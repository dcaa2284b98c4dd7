"""A pneumatic positioning rig for simulation, after Richer & Hurmuzlu (ASME J. Dyn. Sys. Meas.
Control 122(3), 2000): a double-acting single-rod cylinder driven by a 5/3 proportional valve.

States: piston position xp (0 at the start of the stroke), velocity vp, chamber pressures pa, pb
(absolute), and the valve spool position xv (normalised, -1..1).

* Spool: first-order lag of the command, xv' = (clamp((V - V_c)/V_h, -1, 1) - xv)/tau_v.
* Orifices: xv > 0 connects supply -> chamber A and chamber B -> exhaust, xv < 0 the opposite;
  each path opens with area A_max |xv| (a linear spool) plus a leakage area A_leak, which makes
  the chamber pressures well defined with the spool centred, as on a real valve.
* Mass flow through an orifice from p_u to p_d (ISO 6358 / Saint-Venant): choked below the
  critical pressure ratio r_cr = (2/(k+1))^(k/(k-1)) = 0.528,
      m' = C_d A p_u / sqrt(R T) * Psi(p_d/p_u),
      Psi(r) = sqrt(2k/(k-1) (r^(2/k) - r^((k+1)/k)))  for r > r_cr, Psi(r_cr) otherwise,
  with the sign of p_u - p_d.
* Chambers, polytropic air (exponent n) with dead volumes V_0:
      pa' = n/Va (R T ma' - pa Aa vp),   Va = V0a + Aa xp,
      pb' = n/Vb (R T mb' + pb Ab vp),   Vb = V0b + Ab (stroke - xp).
* Piston: M vp' = pa Aa - pb Ab - p_atm (Aa - Ab) - beta vp - F_c tanh(vp/v_s) + F_stop,
  the end stops a stiff spring-damper beyond 0 and the stroke; plus the spec's external
  disturbance w(t, x, y) as an acceleration.

Parameters, each with its source or marked as assumed (PARAMETERS below); a spec overrides any
of them in [simulation.pneumatic].
"""

from __future__ import annotations

import math

import sympy as sp

from ..errors import SpecError
from ..laws.base import Param, Signal, State
from ..symbolic import Clamp, Positive, Select

# name -> (value, unit, source)
PARAMETERS = {
    "stroke": (0.5, "m", "500 mm stroke (Section VI; MLO-POT-500 sensor range)"),
    "bore": (0.025, "m", "assumed: a Festo DSNU/DNC-25 class cylinder bore of 25 mm"),
    "rod": (0.010, "m", "assumed: 10 mm piston rod of that bore size"),
    "mass": (1.5, "kg", "assumed: piston, rod and carriage"),
    "beta": (30.0, "N s/m", "assumed: viscous friction (Richer & Hurmuzlu-order values)"),
    "f_coulomb": (8.0, "N", "assumed: Coulomb friction of seals and guide"),
    "v_stribeck": (0.005, "m/s", "assumed: smoothing velocity of the Coulomb term (tanh)"),
    "p_supply": (7.0e5, "Pa", "6 bar gauge supply, the MPYE's nominal operating pressure"),
    "p_atm": (1.013e5, "Pa", "standard atmosphere (exhaust)"),
    "temperature": (293.15, "K", "assumed: supply air at 20 C"),
    "r_gas": (287.0, "J/(kg K)", "air"),
    "kappa": (1.4, "-", "air, ratio of specific heats (orifice flow)"),
    "n_poly": (1.2, "-", "assumed: polytropic exponent of the chambers (between 1 and kappa)"),
    "dead_a": (1.0e-5, "m^3", "assumed: dead volume of chamber A with its tubing"),
    "dead_b": (1.0e-5, "m^3", "assumed: dead volume of chamber B with its tubing"),
    "c_d": (0.8, "-", "assumed: discharge coefficient"),
    "a_max": (1.48e-5, "m^2", "from the MPYE-5-1/8-HF nominal flow 700 l/min (6 -> 5 bar): C_d A = 11.8 mm^2"),
    "a_leak": (1.5e-7, "m^2", "assumed: spool leakage, 1 % of the full opening"),
    "tau_valve": (0.003, "s", "assumed: spool time constant (a ~50 Hz first-order valve)"),
    "v_centre": (5.0, "V", "MPYE centre position (no flow) at 5 V"),
    "v_half": (5.0, "V", "MPYE command range 0-10 V: full opening at 0 V and 10 V"),
    "k_stop": (1.0e6, "N/m", "assumed: end-stop stiffness"),
    "c_stop": (2.0e3, "N s/m", "assumed: end-stop damping"),
}


def parse_pneumatic(table):
    """[simulation.pneumatic]: overrides of PARAMETERS (numbers > 0 unless documented)."""
    values = {k: v for k, (v, _, _) in PARAMETERS.items()}
    if table is not None:
        for key in list(table.data):
            if key not in PARAMETERS:
                raise SpecError(table.key(key), f"unknown rig parameter (known: {', '.join(PARAMETERS)})")
            values[key] = table.number(key, gt=0.0)
        table.finish()
    if values["rod"] >= values["bore"]:
        raise SpecError(table.key("rod") if table else "simulation.pneumatic.rod", "the rod must be thinner than the bore")
    return values


def _flow(pu, pd, area, p, S):
    """Signed orifice mass flow from pu to pd (Saint-Venant, choked below r_cr)."""
    k = p["kappa"]
    r_cr = sp.Float((2 / (k + 1)) ** (k / (k - 1)))
    psi_cr = sp.Float(math.sqrt(2 * k / (k - 1) * ((2 / (k + 1)) ** (2 / k) - (2 / (k + 1)) ** ((k + 1) / k))))

    def one_way(hi, lo):
        r = lo / hi
        psi = sp.sqrt(Clamp(sp.Float(2 * k / (k - 1)) * (r ** sp.Float(2 / k) - r ** sp.Float((k + 1) / k)), 0, 1))
        return S["c_d"] * area * hi * Select(Positive(r - r_cr), psi, psi_cr) / sp.sqrt(S["r_gas"] * S["temperature"])

    return Select(Positive(pu - pd), one_way(pu, pd), -one_way(pd, pu))


def build_pneumatic(values, volts, t, w_ext, x_offset):
    """States, signals and params of the rig; input: the valve command ``volts``.

    ``w_ext`` is the spec's disturbance (an acceleration, in x_ctrl = xp - x_offset, y = vp).
    Returns (states, signals, params, position expr for the controller frame, velocity, acc).
    """
    S = {n: sp.Symbol(n, positive=True) for n in PARAMETERS}
    xp, vp, pa, pb, xv = (sp.Symbol(n, real=True) for n in ("xp", "vp", "pa", "pb", "xv"))
    p = dict(values)
    area_a = sp.pi * S["bore"] ** 2 / 4
    area_b = area_a - sp.pi * S["rod"] ** 2 / 4
    cmd = Clamp((volts - S["v_centre"]) / S["v_half"], -1, 1)
    open_pos = S["a_max"] * Clamp(xv, 0, 1) + S["a_leak"]  # supply -> A, B -> exhaust
    open_neg = S["a_max"] * Clamp(-xv, 0, 1) + S["a_leak"]  # supply -> B, A -> exhaust
    sig = lambda n, e, d: Signal(n, sp.Symbol(n, real=True), e, d)  # noqa: E731
    m_a = sig("m_a", _flow(S["p_supply"], pa, open_pos, p, S) - _flow(pa, S["p_atm"], open_neg, p, S), "mass flow into A, kg/s")
    m_b = sig("m_b", _flow(S["p_supply"], pb, open_neg, p, S) - _flow(pb, S["p_atm"], open_pos, p, S), "mass flow into B, kg/s")
    v_a = sig("vol_a", S["dead_a"] + area_a * xp, "volume of A, m^3")
    v_b = sig("vol_b", S["dead_b"] + area_b * (S["stroke"] - xp), "volume of B, m^3")
    rt = S["r_gas"] * S["temperature"]
    stop = (Select(Positive(-xp), -S["k_stop"] * xp - S["c_stop"] * vp, 0)
            + Select(Positive(xp - S["stroke"]), -S["k_stop"] * (xp - S["stroke"]) - S["c_stop"] * vp, 0))  # fmt: skip
    force = sig(
        "force",
        pa * area_a - pb * area_b - S["p_atm"] * (area_a - area_b) - S["beta"] * vp
        - S["f_coulomb"] * sp.tanh(vp / S["v_stribeck"]) + stop,
        "net force on the piston, N",
    )  # fmt: skip
    w = sig("w_ext", w_ext.subs({sp.Symbol("x", real=True): xp - x_offset, sp.Symbol("y", real=True): vp}),
            "external disturbance (acceleration)")  # fmt: skip
    acc = sig("acc", force.symbol / S["mass"] + w.symbol, "piston acceleration, m/s^2")
    states = [
        State("xp", xp, sp.Symbol("x0", real=True) + x_offset, "piston position from the stroke start, m", rate=vp),
        State("vp", vp, sp.Symbol("y0", real=True), "piston velocity, m/s", rate=acc.symbol),
        State("pa", pa, sp.Symbol("pa0", positive=True), "pressure of chamber A, Pa",
              rate=S["n_poly"] / v_a.symbol * (rt * m_a.symbol - pa * area_a * vp)),
        State("pb", pb, sp.Symbol("pb0", positive=True), "pressure of chamber B, Pa",
              rate=S["n_poly"] / v_b.symbol * (rt * m_b.symbol + pb * area_b * vp)),
        State("xv", xv, sp.S.Zero, "valve spool position (normalised)", rate=(cmd - xv) / S["tau_valve"]),
    ]  # fmt: skip
    # chambers at rest in force balance: pa Aa - pb Ab = p_atm (Aa - Ab), pb at mid supply
    aa = math.pi * p["bore"] ** 2 / 4
    ab = aa - math.pi * p["rod"] ** 2 / 4
    pb0 = 0.5 * (p["p_supply"] + p["p_atm"])
    pa0 = (pb0 * ab + p["p_atm"] * (aa - ab)) / aa
    params = [Param(n, S[n], v, f"{PARAMETERS[n][1]}: {PARAMETERS[n][2]}") for n, v in p.items()]
    params += [Param("pa0", sp.Symbol("pa0", positive=True), pa0, "initial pressure of A (force balance), Pa"),
               Param("pb0", sp.Symbol("pb0", positive=True), pb0, "initial pressure of B, Pa")]  # fmt: skip
    signals = [m_a, m_b, v_a, v_b, force, w, acc]
    return states, signals, params, xp - x_offset, vp, acc.symbol
