"""The rig model's terms after the literature (issue 16): each against a closed form.

Heat transfer (Richer & Hurmuzlu 2000: separate alpha_in, alpha_out, alpha_work), the seal leak,
the lumped line (lag L/c, attenuation phi), the second-order spool, the circular-port area map
with overlap, LuGre friction with the Stribeck curve (Canudas de Wit et al. 1995); every term's
off switch (TERMS), with all of them off the model of before; the parse rules of the older keys
and the stiffness bound.  The model's own expressions are evaluated here with sympy (lambdify)
and integrated with scipy, independently of the printers and of the generated loop.
"""

import functools
import math

import numpy as np
import pytest
import sympy as sp
from conftest import EXAMPLES
from scipy.integrate import solve_ivp

from designer.errors import SpecError
from designer.plants import pneumatic as pn
from designer.plants.pneumatic import PARAMETERS, SWITCHES, TERMS, parse_pneumatic, without
from designer.spec import parse_spec
from designer.util.toml_table import Table

DEFAULTS = {k: v for k, (v, _, _) in PARAMETERS.items()}
RT = DEFAULTS["r_gas"] * DEFAULTS["temperature"]
STATE_NAMES = ("xp", "vp", "pa", "pb", "xv", "vv", "z_lugre", "m_la", "m_lb")


def parse(data: dict) -> dict:
    return parse_pneumatic(Table(dict(data), "simulation.pneumatic"))


def numeric(expr, values=DEFAULTS, *args):
    """A float function of ``args`` (sympy symbols) of a building block over the parameters."""
    S = pn.symbols()
    e = sp.sympify(expr).xreplace({S[n]: sp.Float(v) for n, v in values.items()})
    return sp.lambdify(args, e, "math")


class Rig:
    """The whole rig's state rates as float functions (signals substituted in order)."""

    def __init__(self, values=DEFAULTS):
        self.u = sp.Symbol("u", real=True)
        t = sp.Symbol("t", real=True)
        states, signals, params, *_ = pn.build_pneumatic(values, self.u, t, sp.S.Zero, sp.Float(0.25))
        assert tuple(s.name for s in states) == STATE_NAMES
        sub = {p.symbol: sp.Float(p.value) for p in params}
        for s in signals:
            sub[s.symbol] = s.expr.xreplace(sub)
        self.symbols = [s.symbol for s in states]
        args = [*self.symbols, self.u]
        self._rates = sp.lambdify(args, [s.rate.xreplace(sub) for s in states], "math")
        self._signals = {s.name: sp.lambdify(args, sub[s.symbol], "math") for s in signals}

    def rates(self, state, volts=5.0):
        return np.array(self._rates(*state, volts), dtype=float)

    def signal(self, name, state, volts=5.0):
        return float(self._signals[name](*state, volts))


@functools.cache
def default_rig() -> Rig:
    """The default rig's rates, built once (its lambdify is most of a test's time)."""
    return Rig()


def rest(values=DEFAULTS, **changes):
    """The initial state of the rig (mid-stroke, chambers in force balance) with changes."""
    aa = math.pi * values["bore"] ** 2 / 4
    ab = aa - math.pi * values["rod"] ** 2 / 4
    pb0 = 0.5 * (values["p_supply"] + values["p_atm"])
    pa0 = (pb0 * ab + values["p_atm"] * (aa - ab)) / aa
    s = {"xp": 0.25, "vp": 0.0, "pa": pa0, "pb": pb0, "xv": 0.0, "vv": 0.0, "z_lugre": 0.0, "m_la": 0.0, "m_lb": 0.0}
    s.update(changes)
    return [s[n] for n in STATE_NAMES]


def integrate(f, y0, t_end, **kw):
    sol = solve_ivp(f, (0.0, t_end), y0, method="LSODA", rtol=1e-10, atol=1e-13, dense_output=True, **kw)
    assert sol.success, sol.message
    return sol


# --- 1. heat transfer ---------------------------------------------------------------------------


def test_defaults_are_richer_and_hurmuzlus_values():
    assert (DEFAULTS["alpha_in"], DEFAULTS["alpha_out"], DEFAULTS["alpha_work"]) == (1.4, 1.0, 1.2)
    assert DEFAULTS["alpha_in"] == DEFAULTS["kappa"]


@pytest.mark.parametrize("m_dot,alpha", [(2e-4, 1.4), (-2e-4, 1.0)])
def test_charging_and_discharging_a_closed_chamber(m_dot, alpha):
    """A fixed volume V fed a constant net flow m': p(t) = p0 + alpha R T m' t / V with alpha_in
    for a charging chamber and alpha_out for a discharging one."""
    S = pn.symbols()
    p, m = sp.symbols("p m", real=True)
    vol = 1.3e-4
    f = numeric(pn.chamber_rate(p, sp.Float(vol), sp.S.Zero, m, S), DEFAULTS, p, m)
    sol = integrate(lambda t, y: [f(y[0], m_dot)], [4e5], 0.05)
    assert sol.y[0, -1] == pytest.approx(4e5 + alpha * RT * m_dot * 0.05 / vol, rel=1e-9)


def test_volume_work_is_polytropic_with_alpha_work():
    """No flow, the piston moving: p V^alpha_work stays constant, p = p0 (V0/V)^alpha_work."""
    S = pn.symbols()
    p, vol, dvol = sp.symbols("p V dV", real=True)
    f = numeric(pn.chamber_rate(p, vol, dvol, sp.S.Zero, S), DEFAULTS, p, vol, dvol)
    v0, area = 1.0e-4, 4.9e-4
    x = lambda t: 0.05 * math.sin(3.0 * t)
    V = lambda t: v0 + area * x(t)
    sol = integrate(lambda t, y: [f(y[0], V(t), area * 0.15 * math.cos(3.0 * t))], [3e5], 0.4)
    for t in (0.1, 0.25, 0.4):
        assert sol.sol(t)[0] == pytest.approx(3e5 * (v0 / V(t)) ** 1.2, rel=1e-8)


def test_n_poly_alone_sets_all_three_coefficients():
    vals = parse({"n_poly": 1.3})
    assert vals["alpha_in"] == vals["alpha_out"] == vals["alpha_work"] == 0.0  # 0: take n_poly
    S = pn.symbols()
    coeffs = [numeric(a, vals)() for a in pn.heat_coefficients(S)]
    assert coeffs == [1.3, 1.3, 1.3]
    # a coefficient given beside n_poly is kept, the others keep their defaults
    vals = parse({"n_poly": 1.3, "alpha_in": 1.35})
    assert [numeric(a, vals)() for a in pn.heat_coefficients(S)] == [1.35, 1.0, 1.2]


# --- 2. seal leakage --------------------------------------------------------------------------


def _held(values):
    """The rig with the piston held (vp = 0) and the valve closed: no leak, centred spool."""
    return Rig(values), rest(values, xv=0.0)


def test_leak_conserves_mass_and_equalises_with_its_time_constant():
    """Piston held, valve closed (no spool leak, centred inside the overlap): what leaves A enters
    B, and pa - pb decays as exp(-t/tau), 1/tau = c_leak R T (alpha_out/Va + alpha_in/Vb) (A
    discharging, B charging); the common final pressure splits the difference in that ratio."""
    vals = dict(DEFAULTS, a_leak=0.0, c_leak=2e-9)  # a faster leak than the default, for a short run
    rig, s0 = _held(vals)
    s0[2], s0[3] = 5.0e5, 3.0e5
    assert rig.signal("m_a", s0) == rig.signal("m_b", s0) == 0.0  # the valve is closed
    assert rig.signal("net_a", s0) == -rig.signal("net_b", s0) == pytest.approx(-2e-9 * 2e5, rel=1e-15)

    def f(t, y):
        s = list(s0)
        s[2], s[3] = y
        return rig.rates(s)[2:4]

    aa = math.pi * vals["bore"] ** 2 / 4
    ab = aa - math.pi * vals["rod"] ** 2 / 4
    va, vb = vals["dead_a"] + aa * 0.25, vals["dead_b"] + ab * 0.25
    ka, kb = 2e-9 * RT * 1.0 / va, 2e-9 * RT * 1.4 / vb
    tau = 1.0 / (ka + kb)
    sol = integrate(f, [5.0e5, 3.0e5], 5 * tau)
    for t in (0.5 * tau, tau, 3 * tau):
        pa, pb = sol.sol(t)
        assert pa - pb == pytest.approx(2e5 * math.exp(-t / tau), rel=1e-7)
    assert sol.y[0, -1] == pytest.approx(5e5 - ka / (ka + kb) * 2e5 * (1 - math.exp(-5)), rel=1e-8)


def test_default_leak_time_constant():
    """The default leak (about 1 l/min at 5 bar) equalises a held piston's chambers in ~20 s."""
    aa = math.pi * 0.025**2 / 4
    ab = aa - math.pi * 0.01**2 / 4
    tau = 1.0 / (DEFAULTS["c_leak"] * RT * (1.0 / (1e-5 + aa * 0.25) + 1.4 / (1e-5 + ab * 0.25)))
    assert 5.0 < tau < 60.0


# --- 3. lines ---------------------------------------------------------------------------------


def test_line_attenuation_and_lag_closed_forms():
    """phi = exp(-R_t R T L/(2 p c)), R_t = 32 mu/D^2, c = sqrt(kappa R T), tau = L/c."""
    S = pn.symbols()
    p = sp.Symbol("p", positive=True)
    c = math.sqrt(1.4 * RT)
    for L, D, pressure in ((0.5, 0.004, 4e5), (3.0, 0.002, 1.5e5)):
        vals = dict(DEFAULTS, tube_length=L, tube_diameter=D)
        r_t = 32 * 1.81e-5 / D**2
        assert numeric(pn.attenuation(p, S), vals, p)(pressure) == pytest.approx(
            math.exp(-r_t * RT * L / (2 * pressure * c)), rel=1e-13)
        assert numeric(pn.line_time_constant(S), vals)() == pytest.approx(L / c, rel=1e-13)
    assert c == pytest.approx(343.2, abs=0.1)  # the speed of sound at 20 C
    # the default line: 1.46 ms, 0.5 % loss at 4 bar
    assert numeric(pn.line_time_constant(S))() == pytest.approx(1.457e-3, rel=1e-3)
    assert 0.99 < numeric(pn.attenuation(p, S), DEFAULTS, p)(4e5) < 0.999


@pytest.mark.slow
def test_line_step_response():
    """A constant valve flow into line A (chamber pressure held): the chamber-end flow follows
    phi m_valve (1 - exp(-t/tau))."""
    rig = default_rig()
    s0 = rest(xv=0.3)
    m_v = rig.signal("m_a", s0)
    assert m_v > 1e-3
    S = pn.symbols()
    p = sp.Symbol("p", positive=True)
    phi = numeric(pn.attenuation(p, S), DEFAULTS, p)(s0[2])
    tau = numeric(pn.line_time_constant(S))()

    def f(t, y):
        s = list(s0)
        s[7] = y[0]
        return [rig.rates(s)[7]]

    sol = integrate(f, [0.0], 4 * tau)
    for t in (0.3 * tau, tau, 4 * tau):
        assert sol.sol(t)[0] == pytest.approx(phi * m_v * (1 - math.exp(-t / tau)), rel=1e-7)
    # the chamber receives the line's flow, not the valve's
    s1 = list(s0)
    s1[7] = 0.5 * m_v
    assert rig.signal("net_a", s1) == pytest.approx(0.5 * m_v - rig.signal("m_ab", s1), rel=1e-12)
    off = Rig(without(DEFAULTS, "tube"))
    assert off.signal("net_a", s1) == pytest.approx(m_v - off.signal("m_ab", s1), rel=1e-12)
    assert off.rates(s1)[7] == 0.0


# --- 4. spool ---------------------------------------------------------------------------------


def _spool_response(values, volts, t_end):
    rig = Rig(values)
    s0 = rest(values)

    def f(t, y):
        s = list(s0)
        s[4], s[5] = y
        return rig.rates(s, volts)[4:6]

    return integrate(f, [0.0, 0.0], t_end)


def test_second_order_spool_step_response():
    """A step of the command to c = 0.6: xv(t) = c (1 - e^(-zeta w t) (cos w_d t + zeta/sqrt(1 -
    zeta^2) sin w_d t)), w = 2 pi valve_freq, w_d = w sqrt(1 - zeta^2)."""
    sol = _spool_response(DEFAULTS, 8.0, 0.03)
    w, z = 2 * math.pi * 90.0, 0.7
    wd = w * math.sqrt(1 - z * z)
    for t in np.linspace(0.0005, 0.03, 12):
        exact = 0.6 * (1 - math.exp(-z * w * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t)))
        assert sol.sol(t)[0] == pytest.approx(exact, abs=1e-9)
    peak = max(sol.sol(t)[0] for t in np.linspace(0.0, 0.03, 3001))
    assert peak / 0.6 - 1 == pytest.approx(math.exp(-z * math.pi / math.sqrt(1 - z * z)), rel=1e-4)  # 4.6 %


def test_tau_valve_alone_selects_the_first_order_spool():
    vals = parse({"tau_valve": 0.002})
    assert vals["valve_freq"] == 0.0
    sol = _spool_response(vals, 2.0, 0.01)
    for t in (0.001, 0.002, 0.008):
        assert sol.sol(t)[0] == pytest.approx(-0.6 * (1 - math.exp(-t / 0.002)), abs=1e-9)
        assert sol.sol(t)[1] == 0.0  # vv stays 0
    # with valve_freq beside it the second-order spool stays
    assert parse({"tau_valve": 0.002, "valve_freq": 80.0})["valve_freq"] == 80.0


# --- 5. port area -----------------------------------------------------------------------------


def _segment(r, h):
    return r * r * math.acos((r - h) / r) - (r - h) * math.sqrt(2 * r * h - h * h)


def test_circular_port_area_map():
    """Past the overlap o, a circular port of radius r uncovered to h = 2 r (|xv| - o)/(1 - o):
    A = A_max segment(r, h)/(pi r^2) + A_leak; closed below the overlap (the leak only)."""
    S = pn.symbols()
    x = sp.Symbol("x", real=True)
    area = numeric(pn.port_area(x, S), DEFAULTS, x)
    r, o, amax, leak = 1.0, 0.01, 1.48e-5, 1.5e-7
    for xv in (-0.5, 0.0, 0.005, 0.01, 0.02, 0.1, 0.3, 0.505, 0.7, 0.99, 1.0, 1.2):
        h = 2 * r * min(max((xv - o) / (1 - o), 0.0), 1.0)
        assert area(xv) == pytest.approx(amax * _segment(r, h) / (math.pi * r * r) + leak, rel=1e-12, abs=1e-22)
    assert area(0.505) == pytest.approx(amax / 2 + leak, rel=1e-12)  # half the travel: half the circle
    assert area(1.0) == pytest.approx(amax + leak, rel=1e-14)


def test_linear_port_map_is_the_old_one():
    S = pn.symbols()
    x = sp.Symbol("x", real=True)
    area = numeric(pn.port_area(x, S), without(DEFAULTS, "circular_ports", "spool_overlap"), x)
    for xv in (-0.3, 0.0, 0.2, 0.75, 1.0, 1.5):
        assert area(xv) == pytest.approx(1.48e-5 * min(max(xv, 0.0), 1.0) + 1.5e-7, rel=1e-14)
    # a linear port with overlap: the same slope over the shorter travel
    area = numeric(pn.port_area(x, S), without(DEFAULTS, "circular_ports"), x)
    assert area(0.5) == pytest.approx(1.48e-5 * 0.49 / 0.99 + 1.5e-7, rel=1e-14)


# --- 6. friction ------------------------------------------------------------------------------


def _lugre_functions(values=DEFAULTS):
    S = pn.symbols()
    v, z = sp.symbols("v z", real=True)
    g = pn.stribeck_curve(v, S)
    dz, force = pn.lugre(v, z, g, S)
    return numeric(g, values, v), numeric(dz, values, v, z), numeric(force, values, v, z)


def test_steady_friction_is_the_stribeck_curve():
    """At constant velocity z settles where z' = 0 and F = g(v) sgn(v) + sigma2 v, g(v) = F_c +
    (F_s - F_c) exp(-(v/v_s)^2) (Canudas de Wit et al. 1995, eq. 8)."""
    g, dz, force = _lugre_functions()
    for v in (-0.05, -0.004, -1e-4, 2e-4, 0.003, 0.005, 0.02, 0.3):
        stribeck = 8.0 + (12.0 - 8.0) * math.exp(-((v / 0.005) ** 2))
        assert g(v) == pytest.approx(stribeck, rel=1e-14)
        sol = integrate(lambda t, y, v=v: [dz(v, y[0])], [0.0], 40 * 12.0 / (1e5 * abs(v)))
        z = sol.y[0, -1]
        assert force(v, z) == pytest.approx(math.copysign(stribeck, v) + 30.0 * v, rel=1e-7)
    # the curve's peak is F_s at rest and F_c beyond a few v_s
    assert g(0.0) == 12.0 and g(0.05) == pytest.approx(8.0, rel=1e-12)


def _pushed(F, ramp, hold, values=DEFAULTS):
    """The piston mass on LuGre friction alone, pushed by a force raised smoothly (zero slope at
    both ends) from 0 to F over ``ramp``, then held."""
    _, dz, force = _lugre_functions(values)
    m = values["mass"]

    def f(t, y):
        _, v, z = y
        push = F * 0.5 * (1.0 - math.cos(math.pi * min(t / ramp, 1.0)))
        return [v, (push - force(v, z)) / m, dz(v, z)]

    return integrate(f, [0.0, 0.0, 0.0], ramp + hold, max_step=ramp / 200)


def test_sticks_below_breakaway_with_presliding_displacement():
    """A force below F_s, applied slowly: the piston sticks. Its presliding displacement is the
    bristles' x = -(F_s/sigma0) ln(1 - F/F_s) (z' = v (1 - sigma0 z/F_s) for slow v > 0), ~F/sigma0
    for F << F_s, and it stays there (no creep) while the force is held."""
    for F in (1.0, 6.0, 10.0):
        sol = _pushed(F, 2.0, 2.0)
        x_end, v_end, z_end = sol.y[:, -1]
        exact = -(12.0 / 1e5) * math.log(1 - F / 12.0)
        assert x_end == pytest.approx(exact, rel=2e-3)
        assert abs(v_end) < 1e-9 and abs(x_end - sol.sol(3.0)[0]) < 1e-6 * exact  # stuck: no creep
        assert 1e5 * z_end == pytest.approx(F, rel=1e-6)  # the bristles carry the force
    assert -(12.0 / 1e5) * math.log(1 - 1.0 / 12.0) == pytest.approx(1.0 / 1e5, rel=0.05)


def test_slides_above_breakaway():
    """Above F_s the piston breaks away and slides at the Stribeck curve's speed, F = F_c + beta v
    (beyond a few v_s): v = (F - F_c)/beta."""
    sol = _pushed(14.0, 0.2, 1.0)
    assert sol.y[1, -1] == pytest.approx((14.0 - 8.0) / 30.0, rel=1e-6)
    assert sol.y[0, -1] > 0.05


# --- the switches -----------------------------------------------------------------------------


def _old_rates(v, s, volts):
    """The rig model of before issue 16, written here: (xp, vp, pa, pb, xv)'."""
    xp, vp, pa, pb, xv = s
    k = v["kappa"]
    aa = math.pi * v["bore"] ** 2 / 4
    ab = aa - math.pi * v["rod"] ** 2 / 4
    r_cr = (2 / (k + 1)) ** (k / (k - 1))

    def psi(r):
        r = max(r, r_cr)
        return math.sqrt(min(max(2 * k / (k - 1) * (r ** (2 / k) - r ** ((k + 1) / k)), 0.0), 1.0))

    def flow(pu, pd, area):
        if pu > pd:
            return v["c_d"] * area * pu * psi(pd / pu) / math.sqrt(RT)
        return -v["c_d"] * area * pd * psi(pu / pd) / math.sqrt(RT)

    cmd = min(max((volts - 5.0) / 5.0, -1.0), 1.0)
    pos = v["a_max"] * min(max(xv, 0.0), 1.0) + v["a_leak"]
    neg = v["a_max"] * min(max(-xv, 0.0), 1.0) + v["a_leak"]
    ma = flow(v["p_supply"], pa, pos) - flow(pa, v["p_atm"], neg)
    mb = flow(v["p_supply"], pb, neg) - flow(pb, v["p_atm"], pos)
    va, vb = v["dead_a"] + aa * xp, v["dead_b"] + ab * (v["stroke"] - xp)
    stop = (-v["k_stop"] * xp - v["c_stop"] * vp if xp < 0 else 0.0) + (
        -v["k_stop"] * (xp - v["stroke"]) - v["c_stop"] * vp if xp > v["stroke"] else 0.0)
    force = (pa * aa - pb * ab - v["p_atm"] * (aa - ab) - v["beta"] * vp
             - v["f_coulomb"] * math.tanh(vp / v["v_stribeck"]) + stop)  # fmt: skip
    n = v["n_poly"]
    return [vp, force / v["mass"], n / va * (RT * ma - pa * aa * vp), n / vb * (RT * mb + pb * ab * vp),
            (cmd - xv) / v["tau_valve"]]  # fmt: skip


def _states(rng, k=40):
    for _ in range(k):
        yield rest(xp=rng.uniform(-0.001, 0.501), vp=rng.uniform(-0.3, 0.3), pa=rng.uniform(1.1e5, 6.9e5),
                   pb=rng.uniform(1.1e5, 6.9e5), xv=rng.uniform(-1.1, 1.1), vv=rng.uniform(-50, 50),
                   z_lugre=rng.uniform(-1e-4, 1e-4), m_la=rng.uniform(-5e-3, 5e-3),
                   m_lb=rng.uniform(-5e-3, 5e-3)), rng.uniform(-1.0, 11.0)  # fmt: skip


def test_every_term_off_is_the_model_of_before():
    off = without(DEFAULTS, *TERMS)
    rig = Rig(off)
    for s, volts in _states(np.random.default_rng(5)):
        got = rig.rates(s, volts)
        s5 = list(s[:5])
        assert np.allclose(got[:5], _old_rates(off, s5, volts), rtol=1e-10, atol=1e-9), (s, volts)
        assert list(got[5:]) == [0.0, 0.0, 0.0, 0.0]  # the new states stay at their initial 0
    # and every TERMS override is a valid [simulation.pneumatic] value
    assert parse({k: v for t in TERMS.values() for k, v in t.items()}) == off


@pytest.mark.parametrize("term", list(TERMS))
def test_each_switch_changes_the_model(term):
    """Each term alone switched off changes some state rate somewhere (the switch is live)."""
    on, off = default_rig(), Rig(without(DEFAULTS, term))
    diff = max(np.max(np.abs(on.rates(s, u) - off.rates(s, u)) / (1 + np.abs(on.rates(s, u))))
               for s, u in _states(np.random.default_rng(11), 25))  # fmt: skip
    assert diff > 1e-6, term
    assert set(TERMS[term]) <= SWITCHES


# --- parsing and stiffness --------------------------------------------------------------------


def test_zero_is_off_only_for_the_switches():
    for key in SWITCHES:
        assert parse({key: 0})[key] == 0.0
    for key, value, match in (("c_leak", -1e-12, ">= 0"), ("mass", 0.0, "> 0"), ("overlap", 1.0, "< 1"),
                              ("port_circular", 1.5, "<= 1"), ("valve_damping", 0.0, "> 0"),
                              ("sigma0", "stiff", "number"), ("sigma_0", 1.0, "unknown rig parameter")):  # fmt: skip
        with pytest.raises(SpecError, match=match) as e:
            parse({key: value})
        assert e.value.key == f"simulation.pneumatic.{key}"


def _rig_text(extra=""):
    return (EXAMPLES / "pneumatic_rig.toml").read_text() + extra


def test_default_rig_is_within_rk4s_stability_region():
    spec = parse_spec(_rig_text().encode())
    h = spec.sample_time / spec.simulation.plant_substeps
    assert h == 5e-5
    assert pn.integrable(spec.simulation.pneumatic, h) == []
    assert max(abs(lam) for _, lam, _ in pn.fast_modes(spec.simulation.pneumatic)) * h < 2.7
    # the paper's Euler at Ts too
    assert pn.integrable(spec.simulation.pneumatic, 1e-4, "euler") == []


def test_jacobian_of_the_default_rig_at_operating_points():
    """The full rig's Jacobian (central differences) at states of the closed loop's range, the
    bristles at their steady deflection: every |lambda| h < 2.7 at h = 5e-5 s, every stable mode's
    RK4 amplification at most 1, and the unstable ones (the Stribeck curve's falling branch, a
    negative damping) grow as they should, R(z) ~ e^z."""
    rig = default_rig()
    rng = np.random.default_rng(2)
    g = _lugre_functions()[0]
    worst = 0.0
    for xp, vp, xv in ((0.25, 0.0, 0.0), (0.25, 0.016, 0.02), (0.17, -0.016, -0.05), (0.33, 0.1, 0.3),
                       (0.05, -0.3, -0.6), (0.45, 0.0, 0.01)):  # fmt: skip
        s = np.array(rest(xp=xp, vp=vp, xv=xv, pa=rng.uniform(2.5e5, 5.5e5), pb=rng.uniform(2.5e5, 5.5e5)), float)
        s[6] = g(vp) * np.sign(vp) / 1e5  # the bristles' steady deflection
        scale = np.array([1e-3, 1e-3, 1e2, 1e2, 1e-3, 1e-1, 1e-7, 1e-5, 1e-5])
        jac = np.empty((9, 9))
        for j in range(9):
            d = np.zeros(9)
            d[j] = scale[j]
            jac[:, j] = (rig.rates(s + d, 5.2) - rig.rates(s - d, 5.2)) / (2 * scale[j])
        for lam in np.linalg.eigvals(jac):
            z = lam * 5e-5
            gain = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
            assert abs(z) < 2.7, (xp, vp, xv, lam)
            if lam.real <= 0:
                worst = max(worst, abs(gain))
            else:
                assert abs(gain - np.exp(z)) < 1e-6 * abs(z), (xp, vp, xv, lam)
    assert worst <= 1.0 + 1e-9


def test_a_stiff_override_is_refused_naming_its_key():
    with pytest.raises(SpecError, match=r"plant_substeps >= \d+") as e:
        parse_spec(_rig_text("\n[simulation.pneumatic]\nvalve_freq = 10000.0\n").encode())
    assert e.value.key == "simulation.pneumatic.valve_freq"
    with pytest.raises(SpecError, match="bristle") as e:
        parse_spec(_rig_text("\n[simulation.pneumatic]\nsigma0 = 1.0e7\n").encode())
    assert e.value.key == "simulation.pneumatic.sigma0"
    # the same value is accepted with enough substeps
    text = _rig_text("\n[simulation.pneumatic]\nvalve_freq = 10000.0\n").replace("seed = 1\n",
                                                                             "seed = 1\nplant_substeps = 4\n")
    assert parse_spec(text.encode()).simulation.pneumatic["valve_freq"] == 10000.0


@pytest.mark.parametrize("key, value", [("valve_freq", 1e300), ("sigma0", 1e300), ("sigma1", 1e300),
                                        ("valve_damping", 1e300), ("tube_length", 1e-300), ("f_coulomb", 1e-300)])
def test_an_extreme_override_is_refused_not_overflowed(key, value):
    # adversarial pass: the stability polynomial overflowed (OverflowError, exit 3) or gave
    # inf - inf = nan, which "gain > 1" took for stable (valve_freq = 1e300 was accepted and the
    # simulation ended in NaN)
    with pytest.raises(SpecError, match="cannot be integrated") as e:
        parse_spec(_rig_text(f"\n[simulation.pneumatic]\n{key} = {value!r}\n").encode())
    assert e.value.key.startswith("simulation.pneumatic.")


def test_seal_leak_mode_is_the_closed_form_and_bounds_c_leak():
    """The seal's pressure-equalisation mode, piston at an end: 1/tau = c_leak R T alpha (1/V0a + 1/V0b)
    (the linear leak of test_seal_leak_pressure_equalisation with the dead volumes alone); a leak
    coefficient that makes it too fast for the plant step is refused naming c_leak (it was accepted,
    and the simulation went NaN on its second sample)."""
    v = dict(DEFAULTS)
    (lam,) = [m[1] for m in pn.fast_modes(v) if m[0] == "c_leak"]
    rate = v["c_leak"] * v["r_gas"] * v["temperature"] * max(v["alpha_in"], v["alpha_out"], v["n_poly"])
    assert lam == pytest.approx(-rate * (1 / v["dead_a"] + 1 / v["dead_b"]), rel=1e-12)
    assert not [m for m in pn.fast_modes(without(v, "seal_leakage")) if m[0] == "c_leak"]
    for value in (1e300, 1e-4):  # |lambda| h = 2.4e4 at 1e-4 kg/(s Pa)
        with pytest.raises(SpecError, match="cannot be integrated") as e:
            parse_spec(_rig_text(f"\n[simulation.pneumatic]\nc_leak = {value!r}\n").encode())
        assert e.value.key == "simulation.pneumatic.c_leak"


@pytest.mark.parametrize("key", ["n_poly", "alpha_in", "alpha_out", "alpha_work"])
def test_polytropic_coefficients_are_those_of_air(key):
    """Between isothermal (1) and adiabatic (kappa): above 2 is refused, naming the key."""
    assert parse_pneumatic(None)[key] <= 2.0
    with pytest.raises(SpecError, match="<= 2") as e:
        parse_spec(_rig_text(f"\n[simulation.pneumatic]\n{key} = 1e300\n").encode())
    assert e.value.key == f"simulation.pneumatic.{key}"
