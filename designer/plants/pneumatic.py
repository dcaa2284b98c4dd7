"""A pneumatic positioning rig for simulation, after Richer & Hurmuzlu (ASME J. Dyn. Sys. Meas.
Control 122(3), 2000, Part I): a double-acting single-rod cylinder driven by a 5/3 proportional
valve through two tubes, with LuGre friction (Canudas de Wit et al., IEEE TAC 40(3), 1995).

States: piston position xp (0 at the start of the stroke), velocity vp, chamber pressures pa, pb
(absolute), the valve spool position xv (normalised, -1..1) and velocity vv, the LuGre bristle
deflection z_lugre, and the mass flows m_la, m_lb at the chamber ends of the two tubes.

* Spool, second order (natural frequency f_v = valve_freq, damping zeta_v = valve_damping):
      xv'' = w_v^2 (c - xv) - 2 zeta_v w_v xv',   w_v = 2 pi f_v,   c = clamp((V - V_c)/V_h, -1, 1);
  with valve_freq = 0 the first-order lag of before, xv' = (c - xv)/tau_v (and vv stays 0).
* Orifices: xv > 0 connects supply -> A and B -> exhaust, xv < 0 the opposite.  A path whose
  spool travel towards it is s_0 (xv or -xv) opens past the overlap o (a dead band):
      s = clamp((s_0 - o)/(1 - o), 0, 1),
      area = A_max ((1 - k_c) s + k_c F(s)) + A_leak,
      F(s) = (acos(1 - 2s) - (1 - 2s) 2 sqrt(s (1 - s)))/pi,
  F the area of a circular segment of height h = 2 r s, r^2 acos((r-h)/r) - (r-h) sqrt(2rh - h^2),
  over the port's full area pi r^2 (k_c = port_circular: the share of the full opening through
  circular ports; 0 is the linear map of before).  A_leak makes the chamber pressures well defined
  with the spool centred, as on a real valve.
* Mass flow through an orifice from p_u to p_d (ISO 6358 / Saint-Venant): choked below the
  critical pressure ratio r_cr = (2/(k+1))^(k/(k-1)) = 0.528,
      m' = C_d A p_u / sqrt(R T) * Psi(p_d/p_u),
      Psi(r) = sqrt(2k/(k-1) (r^(2/k) - r^((k+1)/k)))  for r > r_cr, Psi(r_cr) otherwise,
  with the sign of p_u - p_d; Psi(r_cr) = 0.6847 for k = 1.4, so the flow is continuous at r_cr
  (before issue 16 the choked value was 0.5233: a 24 % jump, and RK4 lost its order on it).  m_a, m_b: the valve's net flows into line A, B.
* Lines (Richer & Hurmuzlu's tube model, its delay L/c lumped as a first-order lag): per line
      m_l' = (phi(p) m_valve - m_l)/tau_l,   tau_l = L/c,   c = sqrt(k R T),
      phi(p) = exp(-R_t R T L/(2 p c)),   R_t = 32 mu/D^2 (laminar resistance),
  p the chamber's pressure; the chamber receives m_l.  tube_length = 0: no line, m_l = m_valve.
* Seal leakage from A to B, laminar: m_ab = c_leak (pa - pb) (what leaves A enters B).
* Chambers, with separate heat-transfer coefficients (Richer & Hurmuzlu, Part I):
      p' = (R T/V)(alpha_in m_in - alpha_out m_out) - alpha_work (p/V) V',
  m_in, m_out the positive and negative parts of the chamber's net mass flow (A: m_la - m_ab,
  B: m_lb + m_ab), Va = V0a + Aa xp, Vb = V0b + Ab (stroke - xp).  The net flow is split, not
  the valve's gross flows: with both leak paths of a centred valve open at once, coefficients on
  the gross flows would balance the pressure only with the chamber gaining mass for ever.  A
  coefficient of 0 takes n_poly, so alpha_in = alpha_out = alpha_work = 0 is the single
  polytropic exponent of before, p' = n/V (R T m' - p V').
* Piston: M vp' = pa Aa - pb Ab - p_atm (Aa - Ab) - F_f + F_stop, the end stops a stiff
  spring-damper beyond 0 and the stroke; plus the spec's external disturbance w(t, x, y) as an
  acceleration.  Friction F_f, LuGre with the Stribeck curve g:
      g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2),
      z' = v - sigma0 |v| z / g(v),
      F_f = sigma0 z + sigma1 z' + beta v;
  F_s = max(f_static, f_coulomb) (f_static <= f_coulomb: no Stribeck peak), v_s = v_stribeck.
  sigma0 = 0 drops the bristle state: F_f = g(v) tanh(v/v_s) + beta v, which with no Stribeck
  peak is the smoothed Coulomb friction of before (v_stribeck then its smoothing velocity).

Parameters, each with its source or marked as assumed (PARAMETERS below); a spec overrides any
of them in [simulation.pneumatic].  Every added term has an "off" value (:data:`TERMS`), and all
parameters are run-time parameters of the compiled loop, so terms can be switched without a
rebuild.  Rules that keep older specs meaning what they meant:

* a table that sets ``n_poly`` and none of ``alpha_in``, ``alpha_out``, ``alpha_work`` gets all
  three = 0, i.e. n_poly (the single polytropic exponent);
* a table that sets ``tau_valve`` and neither ``valve_freq`` nor ``valve_damping`` gets
  ``valve_freq = 0``, i.e. the first-order spool with that time constant;
* ``v_stribeck`` is now the Stribeck velocity of g(v) (before: the smoothing velocity of the
  Coulomb term's tanh, which it still is with ``sigma0 = 0``).
"""

from __future__ import annotations

import cmath
import math

import sympy as sp

from ..errors import SpecError
from ..laws.base import Param, Signal, State
from ..symbolic import Clamp, Positive, Select

__all__ = ["PARAMETERS", "SWITCHES", "TERMS", "V_CHECK", "attenuation", "build_pneumatic", "chamber_rate", "fast_modes",
           "heat_coefficients", "initial_pressures", "integrable", "line_time_constant", "lugre", "parameter_bounds",
           "parse_pneumatic", "port_area", "segment_fraction", "stribeck_curve", "symbols", "without"]  # fmt: skip

# name -> (value, unit, source)
PARAMETERS = {
    "stroke": (0.5, "m", "500 mm stroke (Section VI; MLO-POT-500 sensor range)"),
    "bore": (0.025, "m", "assumed: a Festo DSNU/DNC-25 class cylinder bore of 25 mm"),
    "rod": (0.010, "m", "assumed: 10 mm piston rod of that bore size"),
    "mass": (1.5, "kg", "assumed: piston, rod and carriage"),
    "beta": (30.0, "N s/m", "assumed: viscous friction (Richer & Hurmuzlu-order values), LuGre's sigma2"),
    "f_coulomb": (8.0, "N", "assumed: Coulomb friction of seals and guide"),
    "v_stribeck": (0.005, "m/s", ("assumed: Stribeck velocity of g(v); with sigma0 = 0 also the smoothing "
                                  "velocity of the Coulomb term (tanh), its meaning before")),
    "p_supply": (7.0e5, "Pa", "6 bar gauge supply, the MPYE's nominal operating pressure"),
    "p_atm": (1.013e5, "Pa", "standard atmosphere (exhaust)"),
    "temperature": (293.15, "K", "assumed: supply air at 20 C"),
    "r_gas": (287.0, "J/(kg K)", "air"),
    "kappa": (1.4, "-", "air, ratio of specific heats (orifice flow, speed of sound)"),
    "n_poly": (1.2, "-", ("assumed: polytropic exponent of the chambers, used where alpha_in, alpha_out or "
                          "alpha_work is 0")),
    "dead_a": (1.0e-5, "m^3", "assumed: dead volume of chamber A with its tubing"),
    "dead_b": (1.0e-5, "m^3", "assumed: dead volume of chamber B with its tubing"),
    "c_d": (0.8, "-", "assumed: discharge coefficient"),
    "a_max": (1.48e-5, "m^2", "from the MPYE-5-1/8-HF nominal flow 700 l/min (6 -> 5 bar): C_d A = 11.8 mm^2"),
    "a_leak": (1.5e-7, "m^2", "assumed: spool leakage, 1 % of the full opening"),
    "tau_valve": (0.003, "s", "assumed: spool time constant of the first-order model (valve_freq = 0)"),
    "v_centre": (5.0, "V", "MPYE centre position (no flow) at 5 V"),
    "v_half": (5.0, "V", "MPYE command range 0-10 V: full opening at 0 V and 10 V"),
    "k_stop": (1.0e6, "N/m", "assumed: end-stop stiffness"),
    "c_stop": (2.0e3, "N s/m", "assumed: end-stop damping"),
    # issue 16: the model to the literature (each term's off value: TERMS)
    "alpha_in": (1.4, "-", ("Richer & Hurmuzlu 2000 Part I: charging close to adiabatic, alpha_in = kappa; "
                            "0: n_poly")),
    "alpha_out": (1.0, "-", ("Richer & Hurmuzlu 2000 Part I: discharging close to isothermal, alpha_out = 1; "
                             "0: n_poly")),
    "alpha_work": (1.2, "-", "Richer & Hurmuzlu 2000 Part I: the volume-work term, alpha = 1.2; 0: n_poly"),
    "c_leak": (4.0e-11, "kg/(s Pa)", ("assumed: laminar leak across the piston seal, about 1 l/min (ANR) at "
                                      "5 bar difference; 0: none")),
    "tube_length": (0.5, "m", ("assumed: 0.5 m of tube from the valve to each chamber (its 6.3e-6 m^3 within "
                               "dead_a, dead_b); 0: no line dynamics")),
    "tube_diameter": (0.004, "m", "assumed: 4 mm inner diameter (a 6 mm tube)"),
    "mu_air": (1.81e-5, "Pa s", "air at 20 C, dynamic viscosity (laminar tube resistance 32 mu/D^2)"),
    "valve_freq": (90.0, "Hz", ("MPYE-5-1/8-HF datasheet: critical frequency about 90 Hz (as quoted in issue "
                                "16), taken as the spool's natural frequency; 0: the first-order tau_valve")),
    "valve_damping": (0.7, "-", "assumed: damping ratio of the spool"),
    "overlap": (0.01, "-", ("assumed: spool overlap, 1 % of the travel either side of centre (a dead band); "
                            "0: none")),
    "port_circular": (1.0, "-", ("assumed: share of the full opening through circular ports (diameter = the "
                                 "opening travel), the rest a rectangular port; 0: the linear map")),
    "f_static": (12.0, "N", ("assumed: breakaway friction, 1.5 f_coulomb (the F_s/F_c of Canudas de Wit et al. "
                             "1995's example); at most f_coulomb (e.g. 0): no Stribeck peak")),
    "sigma0": (1.0e5, "N/m", ("Canudas de Wit et al. 1995 (IEEE TAC 40(3)), their example: LuGre bristle "
                              "stiffness; 0: no bristle state (static friction)")),
    "sigma1": (316.0, "N s/m", "Canudas de Wit et al. 1995, their example: bristle damping sqrt(sigma0)"),
}

#: the keys for which 0 is a documented "off" (or "take n_poly") value rather than an error
SWITCHES = frozenset({"alpha_in", "alpha_out", "alpha_work", "c_leak", "tube_length", "valve_freq", "overlap",
                      "port_circular", "f_static", "sigma0", "sigma1"})  # fmt: skip

#: each added term -> the [simulation.pneumatic] overrides that switch it off (alone; they are
#: run-time parameters too, so ``Loop.run(world=...)`` takes them without a rebuild).  With every
#: term off the model is the rig model of before issue 16, with its choked flow corrected (_flow;
#: tests/test_pneumatic_terms.py compares the rates).  ``without(values, "seal_leakage", ...)``
#: applies them to parsed values.
TERMS = {
    "heat_transfer": {"alpha_in": 0.0, "alpha_out": 0.0, "alpha_work": 0.0},  # all n_poly
    "seal_leakage": {"c_leak": 0.0},
    "tube": {"tube_length": 0.0},
    "spool_second_order": {"valve_freq": 0.0},  # the first-order spool, tau_valve
    "spool_overlap": {"overlap": 0.0},
    "circular_ports": {"port_circular": 0.0},  # the linear area map
    "stribeck": {"f_static": 0.0},  # F_s = F_c: no Stribeck peak
    "lugre": {"sigma0": 0.0},  # no bristle state: F_c tanh(v/v_s) + beta v (with the peak off)
}

#: upper bounds (exclusive) besides "> 0" / ">= 0": key -> bound
_BELOW = {"overlap": 1.0}
#: the polytropic coefficients lie between 1 (isothermal) and kappa (adiabatic); a value above 2 is
#: not air in a cylinder (and makes the chambers' rates as stiff as the value is large)
_AT_MOST = {"port_circular": 1.0, "n_poly": 2.0, "alpha_in": 2.0, "alpha_out": 2.0, "alpha_work": 2.0}
#: the piston speed at which the bristle relaxation's rate is bounded (fast_modes), m/s
V_CHECK = 1.0


def without(values: dict, *terms: str) -> dict:
    """``values`` (a parsed [simulation.pneumatic]) with the named :data:`TERMS` switched off."""
    out = dict(values)
    for name in terms:
        if name not in TERMS:
            raise KeyError(f"unknown rig term {name!r} (known: {', '.join(TERMS)})")
        out.update(TERMS[name])
    return out


def parameter_bounds(key: str) -> dict:
    """The bounds of the rig parameter ``key`` (keyword arguments of
    :func:`designer.util.toml_table.check_number`): > 0, or >= 0 for the keys of :data:`SWITCHES`,
    and the upper bounds of a few.  [simulation.pneumatic] and the ranges [uncertainty] draws a
    rig parameter from are held to them."""
    bounds = {"ge": 0.0} if key in SWITCHES else {"gt": 0.0}
    if key in _BELOW:
        bounds["lt"] = _BELOW[key]
    if key in _AT_MOST:
        bounds["le"] = _AT_MOST[key]
    return bounds


def parse_pneumatic(table):
    """[simulation.pneumatic]: overrides of PARAMETERS -- numbers > 0, or >= 0 for the keys of
    :data:`SWITCHES` (0: the term off); overlap < 1, port_circular <= 1.  The module docstring's
    rules map the older keys n_poly and tau_valve."""
    values = {k: v for k, (v, _, _) in PARAMETERS.items()}
    if table is not None:
        for key in list(table.data):
            if key not in PARAMETERS:
                raise SpecError(table.key(key), f"unknown rig parameter (known: {', '.join(PARAMETERS)})")
            values[key] = table.number(key, **parameter_bounds(key))
        given = set(table.data)
        if "n_poly" in given and not given & {"alpha_in", "alpha_out", "alpha_work"}:
            values.update(TERMS["heat_transfer"])  # 0: each coefficient takes n_poly
        if "tau_valve" in given and not given & {"valve_freq", "valve_damping"}:
            values.update(TERMS["spool_second_order"])  # the first-order spool of that time constant
        table.finish()
    if values["rod"] >= values["bore"]:
        raise SpecError(table.key("rod") if table else "simulation.pneumatic.rod", "the rod must be thinner than the bore")
    return values


def symbols() -> dict:
    """name -> sympy symbol of every parameter (nonnegative for :data:`SWITCHES`, else positive)."""
    return {n: sp.Symbol(n, nonnegative=True) if n in SWITCHES else sp.Symbol(n, positive=True) for n in PARAMETERS}


def _flow(pu, pd, area, p, S):
    """Signed orifice mass flow from pu to pd (Saint-Venant, choked below r_cr)."""
    k = p["kappa"]
    rc = (2 / (k + 1)) ** (k / (k - 1))
    r_cr = sp.Float(rc)
    # Psi at r_cr, where it is largest: sqrt(2k/(k+1)) (2/(k+1))^(1/(k-1)) = 0.6847 for k = 1.4 (the
    # flow is continuous at the choke point; before issue 16 this read (2/(k+1)) for r_cr: 0.5233)
    psi_cr = sp.Float(math.sqrt(2 * k / (k - 1) * (rc ** (2 / k) - rc ** ((k + 1) / k))))

    def one_way(hi, lo):
        r = lo / hi
        psi = sp.sqrt(Clamp(sp.Float(2 * k / (k - 1)) * (r ** sp.Float(2 / k) - r ** sp.Float((k + 1) / k)), 0, 1))
        return S["c_d"] * area * hi * Select(Positive(r - r_cr), psi, psi_cr) / sp.sqrt(S["r_gas"] * S["temperature"])

    return Select(Positive(pu - pd), one_way(pu, pd), -one_way(pd, pu))


def segment_fraction(s):
    """The open share of a circular port of radius r uncovered to the height h = 2 r s (0 <= s <= 1):
    the circular segment r^2 acos((r-h)/r) - (r-h) sqrt(2rh - h^2) over pi r^2."""
    c = 1 - 2 * s
    return (sp.acos(c) - 2 * c * sp.sqrt(s * (1 - s))) / sp.pi


def port_area(travel, S):
    """Opening area of one valve path whose spool travel towards it is ``travel`` (xv or -xv):
    past the overlap, the linear/circular mix of port_circular, plus the leakage area."""
    s = Clamp((travel - S["overlap"]) / (1 - S["overlap"]), 0, 1)
    share = S["port_circular"]
    return S["a_max"] * ((1 - share) * s + share * segment_fraction(s)) + S["a_leak"]


def line_time_constant(S):
    """tau_l = L/c, c = sqrt(kappa R T): the lumped line's lag (its wave's travel time)."""
    return S["tube_length"] / sp.sqrt(S["kappa"] * S["r_gas"] * S["temperature"])


def attenuation(p, S):
    """Richer & Hurmuzlu's line attenuation phi = exp(-R_t R T L/(2 p c)), R_t = 32 mu/D^2."""
    rt = S["r_gas"] * S["temperature"]
    r_t = 32 * S["mu_air"] / S["tube_diameter"] ** 2
    return sp.exp(-r_t * rt * S["tube_length"] / (2 * p * sp.sqrt(S["kappa"] * rt)))


def stribeck_curve(v, S):
    """g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2), F_s = max(f_static, f_coulomb)."""
    fc = S["f_coulomb"]
    fs = Select(Positive(S["f_static"] - fc), S["f_static"], fc)
    return fc + (fs - fc) * sp.exp(-((v / S["v_stribeck"]) ** 2))


def lugre(v, z, g, S, dz=None):
    """(z', friction force) of LuGre over the Stribeck curve's value ``g``; sigma0 = 0: the static
    g tanh(v/v_s) + beta v and z' = 0.  ``dz``: a symbol standing for z' in the force."""
    on = Positive(S["sigma0"])
    rate = Select(on, v - S["sigma0"] * sp.Abs(v) * z / g, 0)
    dz = rate if dz is None else dz
    force = Select(on, S["sigma0"] * z + S["sigma1"] * dz, g * sp.tanh(v / S["v_stribeck"])) + S["beta"] * v
    return rate, force


def heat_coefficients(S):
    """(alpha_in, alpha_out, alpha_work) as used: a coefficient of 0 takes n_poly."""
    return tuple(Select(Positive(S[k]), S[k], S["n_poly"]) for k in ("alpha_in", "alpha_out", "alpha_work"))


def chamber_rate(p, volume, dvolume, net_flow, S):
    """p' = (R T/V)(alpha_in m_in - alpha_out m_out) - alpha_work p V'/V, m_in/m_out the positive and
    negative parts of the chamber's net mass flow."""
    a_in, a_out, a_work = heat_coefficients(S)
    rt = S["r_gas"] * S["temperature"]
    return rt / volume * Select(Positive(net_flow), a_in, a_out) * net_flow - a_work * p * dvolume / volume


def initial_pressures(values: dict) -> tuple[float, float]:
    """``(pa0, pb0)``: the chambers at rest in force balance, pa Aa - pb Ab = p_atm (Aa - Ab), with
    pb at mid supply -- the run's initial pressures, world parameters that follow ``bore``,
    ``rod``, ``p_supply`` and ``p_atm`` (a caller changing those at run time recomputes them)."""
    aa = math.pi * values["bore"] ** 2 / 4
    ab = aa - math.pi * values["rod"] ** 2 / 4
    pb0 = 0.5 * (values["p_supply"] + values["p_atm"])
    return (pb0 * ab + values["p_atm"] * (aa - ab)) / aa, pb0


def build_pneumatic(values, volts, t, w_ext, x_offset):
    """States, signals and params of the rig; input: the valve command ``volts``.

    ``w_ext`` is the spec's disturbance (an acceleration, in x_ctrl = xp - x_offset, y = vp).
    Returns (states, signals, params, position expr for the controller frame, velocity, acc).
    """
    S = symbols()
    xp, vp, pa, pb, xv, vv, z, m_la, m_lb = (sp.Symbol(n, real=True) for n in
                                             ("xp", "vp", "pa", "pb", "xv", "vv", "z_lugre", "m_la", "m_lb"))  # fmt: skip
    p = dict(values)
    area_a = sp.pi * S["bore"] ** 2 / 4
    area_b = area_a - sp.pi * S["rod"] ** 2 / 4
    cmd = Clamp((volts - S["v_centre"]) / S["v_half"], -1, 1)
    sig = lambda n, e, d: Signal(n, sp.Symbol(n, real=True), e, d)  # noqa: E731
    open_pos = sig("area_pos", port_area(xv, S), "open area supply -> A and B -> exhaust, m^2")
    open_neg = sig("area_neg", port_area(-xv, S), "open area supply -> B and A -> exhaust, m^2")
    m_a = sig("m_a", _flow(S["p_supply"], pa, open_pos.symbol, p, S) - _flow(pa, S["p_atm"], open_neg.symbol, p, S),
              "mass flow from the valve into line A, kg/s")  # fmt: skip
    m_b = sig("m_b", _flow(S["p_supply"], pb, open_neg.symbol, p, S) - _flow(pb, S["p_atm"], open_pos.symbol, p, S),
              "mass flow from the valve into line B, kg/s")  # fmt: skip
    line = Positive(S["tube_length"])
    rate_l = 1 / Select(line, line_time_constant(S), 1)  # 1/tau_l (never 1/0: unused without a line)
    d_la = sig("d_m_la", Select(line, (attenuation(pa, S) * m_a.symbol - m_la) * rate_l, 0), "dm_la/dt")
    d_lb = sig("d_m_lb", Select(line, (attenuation(pb, S) * m_b.symbol - m_lb) * rate_l, 0), "dm_lb/dt")
    leak = sig("m_ab", S["c_leak"] * (pa - pb), "seal leakage from A to B, kg/s")
    net_a = sig("net_a", Select(line, m_la, m_a.symbol) - leak.symbol, "net mass flow into chamber A, kg/s")
    net_b = sig("net_b", Select(line, m_lb, m_b.symbol) + leak.symbol, "net mass flow into chamber B, kg/s")
    v_a = sig("vol_a", S["dead_a"] + area_a * xp, "volume of A, m^3")
    v_b = sig("vol_b", S["dead_b"] + area_b * (S["stroke"] - xp), "volume of B, m^3")
    stop = (Select(Positive(-xp), -S["k_stop"] * xp - S["c_stop"] * vp, 0)
            + Select(Positive(xp - S["stroke"]), -S["k_stop"] * (xp - S["stroke"]) - S["c_stop"] * vp, 0))  # fmt: skip
    g = sig("g_stribeck", stribeck_curve(vp, S), "Stribeck curve g(v), N")
    dz_sym = sp.Symbol("d_z_lugre", real=True)
    dz_expr, friction_expr = lugre(vp, z, g.symbol, S, dz=dz_sym)
    dz = Signal("d_z_lugre", dz_sym, dz_expr, "dz_lugre/dt, m/s")
    friction = sig("friction", friction_expr, "friction force, N")
    force = sig("force", pa * area_a - pb * area_b - S["p_atm"] * (area_a - area_b) - friction.symbol + stop,
                "net force on the piston, N")  # fmt: skip
    w = sig("w_ext", w_ext.subs({sp.Symbol("x", real=True): xp - x_offset, sp.Symbol("y", real=True): vp}),
            "external disturbance (acceleration)")  # fmt: skip
    acc = sig("acc", force.symbol / S["mass"] + w.symbol, "piston acceleration, m/s^2")
    second = Positive(S["valve_freq"])
    w_v = 2 * sp.pi * S["valve_freq"]
    states = [
        State("xp", xp, sp.Symbol("x0", real=True) + x_offset, "piston position from the stroke start, m", rate=vp),
        State("vp", vp, sp.Symbol("y0", real=True), "piston velocity, m/s", rate=acc.symbol),
        State("pa", pa, sp.Symbol("pa0", positive=True), "pressure of chamber A, Pa",
              rate=chamber_rate(pa, v_a.symbol, area_a * vp, net_a.symbol, S)),
        State("pb", pb, sp.Symbol("pb0", positive=True), "pressure of chamber B, Pa",
              rate=chamber_rate(pb, v_b.symbol, -area_b * vp, net_b.symbol, S)),
        State("xv", xv, sp.S.Zero, "valve spool position (normalised)",
              rate=Select(second, vv, (cmd - xv) / S["tau_valve"])),
        State("vv", vv, sp.S.Zero, "valve spool velocity (normalised, 1/s; 0 with the first-order spool)",
              rate=Select(second, w_v**2 * (cmd - xv) - 2 * S["valve_damping"] * w_v * vv, 0)),
        State("z_lugre", z, sp.S.Zero, "LuGre bristle deflection, m", rate=dz.symbol),
        State("m_la", m_la, sp.S.Zero, "mass flow at the chamber end of line A, kg/s", rate=d_la.symbol),
        State("m_lb", m_lb, sp.S.Zero, "mass flow at the chamber end of line B, kg/s", rate=d_lb.symbol),
    ]  # fmt: skip
    pa0, pb0 = initial_pressures(p)
    params = [Param(n, S[n], v, f"{PARAMETERS[n][1]}: {PARAMETERS[n][2]}") for n, v in p.items()]
    params += [Param("pa0", sp.Symbol("pa0", positive=True), pa0, "initial pressure of A (force balance), Pa"),
               Param("pb0", sp.Symbol("pb0", positive=True), pb0, "initial pressure of B, Pa")]  # fmt: skip
    signals = [open_pos, open_neg, m_a, m_b, d_la, d_lb, leak, net_a, net_b, v_a, v_b, g, dz, friction, force, w, acc]
    return states, signals, params, xp - x_offset, vp, acc.symbol


def _rk4_gain(z: complex) -> float:
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


#: |lambda h| beyond which neither solver is stable (RK4's region ends below |z| = 2.9, Euler's at
#: 2); the polynomial is not evaluated there, where it overflows or gives inf - inf = nan
_Z_UNSTABLE = 4.0


def fast_modes(values: dict) -> list:
    """The rig's fast linear(ised) modes whose eigenvalues have a closed form: (key, eigenvalue 1/s,
    what), the key the one a spec would change.  The chambers' orifice modes have none (their rate
    grows without bound as the pressure ratio nears 1) and are not listed."""
    v = values
    out = []
    if v["valve_freq"] > 0:
        w, zeta = 2 * math.pi * v["valve_freq"], v["valve_damping"]
        root = cmath.sqrt(zeta * zeta - 1)
        out += [("valve_freq", w * (-zeta + root), "spool (second order)"),
                ("valve_freq", w * (-zeta - root), "spool (second order)")]  # fmt: skip
    else:
        out.append(("tau_valve", -1.0 / v["tau_valve"], "spool (first order)"))
    if v["tube_length"] > 0:
        c = math.sqrt(v["kappa"] * v["r_gas"] * v["temperature"])
        out.append(("tube_length", -c / v["tube_length"], "line lag"))
    m = v["mass"]
    if v["sigma0"] > 0:
        damp = v["sigma1"] + v["beta"]
        for s in (-1, 1):
            disc = cmath.sqrt(damp * damp - 4 * m * v["sigma0"])
            out.append(("sigma0", (-damp + s * disc) / (2 * m), "LuGre presliding (mass on the bristles)"))
        out.append(("sigma0", -v["sigma0"] * V_CHECK / v["f_coulomb"], f"LuGre bristle relaxation at {V_CHECK:g} m/s"))
    disc = cmath.sqrt(v["c_stop"] ** 2 - 4 * m * v["k_stop"])
    out += [("k_stop", (-v["c_stop"] + s * disc) / (2 * m), "end stop") for s in (-1, 1)]
    if v["c_leak"] > 0:  # pa - pb equalising through the seal, the piston at an end (the dead volumes alone)
        alpha = max(v["alpha_in"], v["alpha_out"], v["n_poly"])
        rate = v["c_leak"] * v["r_gas"] * v["temperature"] * alpha * (1 / v["dead_a"] + 1 / v["dead_b"])
        out.append(("c_leak", -rate, "seal leakage (pressure equalisation)"))
    return out


def integrable(values: dict, step: float, solver: str = "rk4") -> list:
    """The :func:`fast_modes` an explicit solver of ``step`` seconds cannot integrate stably:
    (key, |lambda| step, what) where the step's amplification |R(lambda step)| exceeds 1 (RK4:
    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, about |z| < 2.7 from the imaginary axis to the real
    one; Euler: R(z) = 1 + z)."""
    bad = []
    for key, lam, what in fast_modes(values):
        z = complex(lam) * step
        if not (cmath.isfinite(z) and abs(z) < _Z_UNSTABLE):  # overflowed (nan, inf) or far outside
            bad.append((key, abs(z) if cmath.isfinite(z) else math.inf, what))
            continue
        gain = _rk4_gain(z) if solver == "rk4" else abs(1 + z)
        if not gain <= 1.0:
            bad.append((key, abs(z), what))
    return bad
