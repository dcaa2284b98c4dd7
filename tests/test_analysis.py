"""designer analyze and the frequency-response checks, against closed forms derived here.

Every reference below is written out independently of designer/analysis (from the paper's
equations by hand), so a wrong derivation in the code path shows up as a difference.
"""

import json
import math

import control as ct
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from conftest import EXAMPLES, make_spec, to_toml, without_table
from designer.analysis import analyze, jsonable, write_plots
from designer.analysis import core, describing, discrete, response, tk_map
from designer.analysis import transfer as tr
from designer.analysis.margins import freqresp, margins
from designer.checks import run_checks
from designer.cli import main
from designer.errors import SpecError
from designer.model import build_model
from designer.spec import load_spec, parse_spec


#: the gains this module's closed forms are written for (rho, T, k = 50, 0.01, 2), stated here rather
#: than taken from conftest's BASE, which may change
GAINS = {"controller.rho": 50.0, "controller.filter.T": 0.01, "controller.filter.k": 2.0}


def model_of(**changes):
    return build_model(parse_spec(to_toml(make_spec(**{**GAINS, **changes})).encode()))


def linear(**changes):  # p = q: the loop is linear and every figure has a closed form
    base = {"controller.p": 3, "controller.q": 3}
    base.update(changes)
    return model_of(**base)


FIRST = {"controller.filter": {"order": 1, "T": 0.01}}


# --------------------------------------------------------------------------- transfer functions
@pytest.mark.parametrize("T", [0.003, 0.01, 0.2])
def test_error_of_21_closed_form(T):
    """|E(jw)| = T w / sqrt(1 + T^2 w^2) for Gf = 1/(T s + 1), eq. (21)/(22)."""
    m = model_of(**{"controller.filter": {"order": 1, "T": T}})
    w = np.array([0.1, 1.0, 37.0, 1e3])
    got = np.abs(freqresp(ct.ss(tr.error_tf(m)), w))
    assert got == pytest.approx(T * w / np.sqrt(1 + (T * w) ** 2), rel=1e-12)


@pytest.mark.parametrize("k", [0.3, 1 / math.sqrt(2), 2.0])
def test_error_of_24_closed_form(k):
    """|E|^2 = (x^4 + 4k^2 x^2)/((1 - x^2)^2 + 4k^2 x^2), x = T w, for (24)/(25)."""
    T = 0.01
    m = model_of(**{"controller.filter.k": k})
    w = np.array([0.5, 50.0, 100.0, 3e3])
    x = T * w
    ref = np.sqrt((x**4 + 4 * k**2 * x**2) / ((1 - x**2) ** 2 + 4 * k**2 * x**2))
    assert np.abs(freqresp(ct.ss(tr.error_tf(m)), w)) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_estimator_is_23_or_26(order):
    """u_n/sigma of the realised states: -rho/(T s) (23) or -rho/(T^2 s^2 + 2 T k s) (26)."""
    rho, T, k = 50.0, 0.01, 2.0
    m = model_of(**({"controller.filter": {"order": 1, "T": T}} if order == 1 else {}))
    s = 1j * np.array([0.3, 7.0, 400.0])
    ref = -rho / (T * s) if order == 1 else -rho / (T**2 * s**2 + 2 * T * k * s)
    assert freqresp(tr.estimator_ss(m), s.imag) == pytest.approx(ref, rel=1e-12)
    assert freqresp(ct.ss(tr.estimator_tf(m)), s.imag) == pytest.approx(ref, rel=1e-12)


def test_loop_poles_are_the_check_l_jacobian_and_the_closed_form():
    """feedback(L) poles = eig of check (l)'s Jacobian = roots of (s + 1)(T^2 s^3 + ...)."""
    rho, T, k = 50.0, 0.01, 2.0
    m = linear()
    L = tr.linear_loop(m)
    cl = np.sort_complex(ct.feedback(L.loop(), 1).poles())
    _, J = tr.error_jacobian(m)
    jac = np.sort_complex(np.linalg.eigvals(np.array(J.subs(m.param_values), dtype=float)))
    cubic = np.roots([T**2, 2 * T * k + rho * T**2, 2 * T * k * rho, rho])
    ref = np.sort_complex(np.concatenate([[-1.0], cubic]))
    assert cl == pytest.approx(ref, rel=1e-9)
    assert jac == pytest.approx(ref, rel=1e-9)


def _loop_closed_form(rho, T, k):
    """L(s) at the plant input for p = q, by hand: e1 = tau/s^2, sigma = (1 + s) e1,
    u_eq = -e2 - rho sigma, u_n = -rho sigma/(T^2 s^2 + 2 T k s): L = (s + (rho - H)(1 + s))/s^2."""
    s = ct.tf("s")
    H = -rho / (T**2 * s**2 + 2 * T * k * s)
    return (s + (rho - H) * (1 + s)) / s**2


def test_loop_transfer_and_margins_against_python_control():
    rho, T, k = 50.0, 0.01, 2.0
    L = tr.linear_loop(linear())
    ref = _loop_closed_form(rho, T, k)
    w = np.logspace(-1, 4, 7)
    assert freqresp(L.loop(), w) == pytest.approx(freqresp(ct.ss(ref), w), rel=1e-9)
    mine = margins(L.loop())
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(ref)
    assert mine["phase_margin_deg"] == pytest.approx(pm, rel=1e-8)
    assert mine["crossover_rad_s"] == pytest.approx(wgc, rel=1e-8)
    assert mine["gain_margin_lower"] == pytest.approx(gm, rel=1e-8)  # conditionally stable: gm < 1
    assert mine["gain_margin_upper"] == math.inf
    assert mine["delay_margin_s"] == pytest.approx(math.radians(pm) / wgc, rel=1e-8)


def test_lower_gain_margin_is_where_the_loop_loses_stability():
    """Scaling the loop by kappa: 1 + kappa L = 0 <=> s^2 D_H + kappa N(s) = 0, solved by hand."""
    rho, T, k = 50.0, 0.01, 2.0
    gl = margins(tr.linear_loop(linear()).loop())["gain_margin_lower"]
    dh = np.array([T**2, 2 * T * k, 0.0])  # T^2 s^2 + 2 T k s

    def stable(kappa):
        # s^2 dh + kappa (s dh + rho (1 + s)(dh + 1))
        num = np.polyadd(np.polymul([1, 0], dh), rho * np.polymul([1, 1], np.polyadd(dh, [1.0])))
        char = np.polyadd(np.polymul([1, 0, 0], dh), kappa * num)
        return np.all(np.roots(char).real < 0)

    assert stable(gl * 1.001) and not stable(gl * 0.999)


def test_closed_loop_estimation_error_closed_form():
    """p = q: sigma' = -rho sigma + w~ and w_hat = rho Gf/(1 - Gf) sigma give
    w~/w = (s + rho)(1 - Gf) / ((s + rho)(1 - Gf) + rho Gf)."""
    rho, T, k = 50.0, 0.01, 2.0
    L = tr.linear_loop(linear())
    w = np.array([0.2, 3.0, 40.0, 500.0])
    s = 1j * w
    gf = 1 / (T**2 * s**2 + 2 * T * k * s + 1)
    ref = (s + rho) * (1 - gf) / ((s + rho) * (1 - gf) + rho * gf)
    assert freqresp(L.estimation_error(), w) == pytest.approx(ref, rel=1e-10)


# --------------------------------------------------------------------------- bandwidth, overshoot
@pytest.mark.parametrize("k", [0.2, 0.5, 1 / math.sqrt(2), 1.0, 3.0])
def test_bandwidth_of_24(k):
    """|Gf|^2 = 1/2: x^4 + (4k^2 - 2) x^2 - 1 = 0; at k = 1/sqrt(2) the bandwidth is 1/T."""
    T = 0.01
    bw = response.bandwidth(tr.filter_tf(model_of(**{"controller.filter.k": k})))
    x2 = 1 - 2 * k**2 + math.sqrt((1 - 2 * k**2) ** 2 + 1)
    assert bw == pytest.approx(math.sqrt(x2) / T, rel=1e-12)
    if k == 1 / math.sqrt(2):
        assert bw == pytest.approx(1 / T, rel=1e-12)
    assert bw == pytest.approx(ct.bandwidth(tr.filter_tf(model_of(**{"controller.filter.k": k})),
                                            dbdrop=-20 * math.log10(math.sqrt(2))), rel=1e-6)  # fmt: skip


def test_bandwidth_of_21():
    assert response.bandwidth(tr.filter_tf(model_of(**FIRST))) == pytest.approx(100.0, rel=1e-12)


@pytest.mark.parametrize("k", [0.1, 0.3, 0.5, 0.9])
def test_step_overshoot_of_24(k):
    """Overshoot of w_hat = Gf w for a step in w: exp(-pi k / sqrt(1 - k^2)) for k < 1."""
    ov, _ = response.step_overshoot(ct.ss(tr.filter_tf(model_of(**{"controller.filter.k": k}))))
    assert ov == pytest.approx(math.exp(-math.pi * k / math.sqrt(1 - k * k)), rel=1e-7)


@pytest.mark.parametrize("changes", [{"controller.filter.k": 1.0}, {"controller.filter.k": 2.5}, FIRST])
def test_no_step_overshoot(changes):
    assert response.step_overshoot(ct.ss(tr.filter_tf(model_of(**changes))))[0] == 0.0


@pytest.mark.parametrize("rho,T", [(50.0, 0.01), (500.0, 0.02)])
def test_un_transient_peak_closed_form(rho, T):
    """p = q, filter (21): sigma' = -rho sigma + u_n, u_n' = -(rho/T) sigma, sigma(0) = s0 give
    u_n = -s0 wn^2/(s^2 + 2 z wn s + wn^2), wn^2 = rho/T, 2 z wn = rho; its peak by hand."""
    s0 = 0.7
    m = linear(**{"controller.rho": rho, "controller.filter": {"order": 1, "T": T}})
    L = tr.linear_loop(m)
    peak, _ = response.peak(L.A, L.out["u_n"], L.x0_sigma(s0))
    wn = math.sqrt(rho / T)
    z = rho / (2 * wn)
    if z < 1:
        ref = s0 * wn * math.exp(-z * math.acos(z) / math.sqrt(1 - z * z))
    else:
        p1, p2 = wn * (z - math.sqrt(z * z - 1)), wn * (z + math.sqrt(z * z - 1))
        t = math.log(p2 / p1) / (p2 - p1)
        ref = s0 * wn**2 * (math.exp(-p1 * t) - math.exp(-p2 * t)) / (p2 - p1)
    assert peak == pytest.approx(ref, rel=1e-8)


# --------------------------------------------------------------------------- discretisation
@pytest.mark.parametrize("k", [0.5, 2.0])
def test_euler_bounds_closed_forms(k):
    """Gf (24): Ts < 2kT (k <= 1), 2T/(k + sqrt(k^2 - 1)) (k > 1); with u_n = -w_hat fed back the
    poles are 0 and -2k/T: Ts < T/k.  euler_max_Ts_estimator is the smaller."""
    T = 0.01
    res = core.linear_figures(model_of(**{"controller.filter.k": k}), full=False)
    filt = 2 * k * T if k <= 1 else 2 * T / (k + math.sqrt(k * k - 1))
    assert res["euler_max_Ts_filter"] == pytest.approx(filt, rel=1e-12)
    assert res["euler_max_Ts_estimator_loop"] == pytest.approx(T / k, rel=1e-12)
    assert res["euler_max_Ts_estimator"] == pytest.approx(min(filt, T / k), rel=1e-12)


@pytest.mark.slow
def test_euler_bound_21_and_loop_bound_matches_check_l():
    m = linear(**FIRST)
    res = core.linear_figures(m, full=False)
    assert res["euler_max_Ts_filter"] == pytest.approx(0.02, rel=1e-12)  # Ts < 2T
    assert res["euler_max_Ts_estimator_loop"] == math.inf  # u_n = -rho sigma/(T s): a pure integrator
    checks = {r.id: r for r in run_checks(m)}
    assert res["euler_max_Ts_loop"] == pytest.approx(checks["l"].data["euler_max_Ts_loop"], rel=1e-12)


def test_euler_is_python_controls_euler_and_the_sampled_loop_agrees():
    m = model_of()
    H = tr.estimator_ss(m)
    mine = discrete.euler(H, 1e-4)
    ref = ct.sample_system(H, 1e-4, method="euler")
    for a, b in zip((mine.A, mine.B, mine.C, mine.D), (ref.A, ref.B, ref.C, ref.D)):
        assert np.allclose(a, b, rtol=1e-14, atol=0)
    L = tr.linear_loop(linear())
    for delay in (False, True):
        rad = max(abs(np.linalg.eigvals(L.sampled_matrix(delay=delay))))
        rad_ct = max(abs(ct.feedback(L.loop_sampled(delay=delay), 1).poles()))
        assert rad == pytest.approx(rad_ct, abs=1e-9)


def test_euler_departure_is_half_w_ts_at_low_frequency():
    """Forward Euler puts s -> (z - 1)/Ts = j w (1 + j w Ts/2 + ...): relative error ~ w Ts/2."""
    m = model_of()
    H = tr.estimator_ss(m)
    d = discrete.departure(H, discrete.euler(H, 1e-4), [0.1, 1.0])
    for row in d:
        assert row["relative_error"] == pytest.approx(row["omega"] * 1e-4 / 2, rel=1e-2)


# --------------------------------------------------------------------------- describing functions
@pytest.mark.parametrize("a", [1 / 3, 15 / 17, 1.0, 19 / 17, 5 / 3])
def test_df_constant_by_quadrature(a):
    """N(A) = (1/(pi A)) int_0^2pi sig(A sin t)^a sin t dt = c(a) A^(a-1)."""
    A = 0.37
    val, _ = quad(lambda t: math.copysign(abs(A * math.sin(t)) ** a, math.sin(t)) * math.sin(t), 0, 2 * math.pi,
                  limit=200)  # fmt: skip
    assert val / (math.pi * A) == pytest.approx(describing.df_gain(a, A), rel=1e-9)
    if a == 1.0:
        assert describing.df_constant(1.0) == pytest.approx(1.0, rel=1e-15)


def test_quasi_linear_polynomial_closed_form():
    """With sig(e2)^a -> Na e2 and sig(e2)^(2-a) -> Nb e2, by hand:
    [s^2 + (Nb/a) s](T^2 s^2 + 2Tks) + rho (T^2 s^2 + 2Tks + 1)(1 + Na s) = 0 (over T^2)."""
    m = model_of(**{"controller.rho": 2.0, "controller.filter.k": 0.5})
    q = describing.QuasiLinear(m)
    s, Nb, Na = sp.symbols("s N0 N1")  # exponents sorted: 1/3 (u_eq) first, 5/3 (surface) second
    assert [str(r) for r in q.exponents] == ["1/3", "5/3"]
    a, rho, T, k = sp.Rational(5, 3), 2, sp.Rational(1, 100), sp.Rational(1, 2)
    dh = T**2 * s**2 + 2 * T * k * s
    ref = ((s**2 + Nb / a * s) * dh + rho * (dh + 1) * (1 + Na * s)) / T**2
    assert sp.expand(q.char_poly - ref) == 0


def test_routh_counts_right_half_plane_roots():
    for roots in ([-1, -2, -3], [1, -2, -3], [0.5 + 2j, 0.5 - 2j, -1], [-0.1 + 5j, -0.1 - 5j, 2, 3]):
        coeffs = np.real(np.poly(roots))
        assert describing.routh_rhp(coeffs) == sum(np.real(roots) > 0)


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes,amp,freq_hz",
    [
        ({"controller.rho": 2.0, "controller.filter.k": 0.5}, 0.19, 3.3),  # the brief's measurements
        ({"controller.rho": 50.0, "controller.filter.k": 0.5}, 4.7e-3, 5.5),
        ({"controller.rho": 20.0, "controller.filter.k": 1.0}, 5.0e-3, 2.0),
    ],
)
def test_harmonic_balance_predicts_the_simulated_limit_cycles(changes, amp, freq_hz):
    m = model_of(**changes)
    hb = describing.harmonic_balance(m)
    stable = [c for c in hb["cycles"] if c["stable"]]
    assert len(stable) == 1
    cyc = stable[0]
    (cmp,) = describing.compare(m, hb, 20.0)
    sim = cmp["simulated"]
    assert sim["kind"] == "limit cycle"
    # the simulation reproduces the issue's measurements ...
    assert sim["e1_amplitude"] == pytest.approx(amp, rel=0.05)
    assert sim["frequency_hz"] == pytest.approx(freq_hz, rel=0.05)
    # ... and the describing function predicts them (measured: within 3 % and 2 %)
    assert cyc["e1_amplitude"] == pytest.approx(sim["e1_amplitude"], rel=0.05)
    assert cyc["frequency_hz"] == pytest.approx(sim["frequency_hz"], rel=0.03)


def test_harmonic_balance_finds_the_threshold_cycle():
    """rho = 20, k = 1: an unstable cycle below the stable one -- small oscillations decay."""
    hb = describing.harmonic_balance(model_of(**{"controller.rho": 20.0, "controller.filter.k": 1.0}))
    kinds = [(c["stable"], round(c["e1_amplitude"], 5)) for c in hb["cycles"]]
    assert [k for k, _ in kinds] == [False, True]
    assert kinds[0][1] < kinds[1][1]


@pytest.mark.slow
def test_describing_function_misses_the_near_relay_cycle():
    """A known limit of the method, kept honest: at p/q = 37/19, sig(e2)^(1/19) in u_eq is nearly
    a relay, the loop cycles (5.4e-3 at 1.6 Hz, measured) and harmonic balance predicts nothing;
    check (df) reports the disagreement as a warning."""
    m = model_of(**{"controller.p": 37, "controller.q": 19})
    assert describing.harmonic_balance(m)["cycles"] == []
    e1, e2, ts = describing.simulate_from(m, [0.01, -0.01, 0.0, 0.0], 20.0)
    sim = describing.measure(e1, e2, ts, 0.01)
    assert sim.kind == "limit cycle" and sim.e1_amplitude == pytest.approx(5.4e-3, rel=0.05)
    r = {c.id: c for c in run_checks(m)}
    assert r["df"].severity == "warning" and "DISAGREE" in r["df"].message


def test_no_cycle_for_the_paper_example_and_none_for_p_equals_q():
    assert describing.harmonic_balance(build_model(load_spec(EXAMPLES / "paper_sim.toml")))["cycles"] == []
    assert describing.harmonic_balance(linear())["applicable"] is False


# --------------------------------------------------------------------------- (T, k) map and claims
def test_pareto_front():
    P = tk_map.Point
    pts = [P(1, 1, True, 0.1, 0.1, 5.0, 1), P(2, 1, True, 0.2, 0.2, 4.0, 1), P(3, 1, True, 0.3, 0.3, 6.0, 1),
           P(4, 1, False, 0.01, 0.01, math.inf, 1), P(5, 1, True, 0.05, 0.05, 9.0, 1)]  # fmt: skip
    assert tk_map.pareto(pts, "error_paper") == [1, 0, 4]  # sorted by transient; 2 dominated, 3 unstable


@pytest.mark.slow
def test_claim_T_fails_where_T_w_exceeds_one():
    """At w = 300 rad/s, T w = 3: |E| of (24) is past its peak, so a smaller T no longer shrinks
    the error -- the paper's claim is local to T w << 1 (analyze's linear claims)."""
    m = model_of(**{"analysis": {"disturbance_frequencies": [300.0]}})
    res = analyze(m, simulate=False, grid_points=3)
    c = {x["id"]: x for x in res["claims"]}
    assert c["T"]["holds_at_design"] is False and "DOES NOT HOLD" in c["T"]["message"]
    m = model_of(**{"analysis": {"disturbance_frequencies": [0.5]}})
    c = {x["id"]: x for x in analyze(m, simulate=False, grid_points=3)["claims"]}
    assert c["T"]["holds_at_design"] is True and c["k"]["holds_at_design"] is True


def test_claim_k_cost_matches_the_bandwidth_closed_form():
    m = model_of(**{"controller.filter.k": 0.5})
    ev = tk_map.Evaluator(m, [1.0], 1.0)
    grid = tk_map.sweep(ev, *tk_map.default_grid(m, 3))
    c = tk_map.claim_k(ev, grid)

    def bw(k):
        return math.sqrt(1 - 2 * k**2 + math.sqrt((1 - 2 * k**2) ** 2 + 1)) / 0.01

    assert c["cost"]["bandwidth_ratio"] == pytest.approx(bw(0.5 * tk_map.LOCAL) / bw(0.5), rel=1e-10)
    assert c["holds_at_design"] is True


@pytest.mark.slow
def test_unstable_design_is_analysed_honestly():
    """p = q, k = 0.3, rho = 2: 4k^2 + 2kT rho < 1, the loop is unstable; analyze still reports."""
    m = linear(**{"controller.rho": 2.0, "controller.filter.k": 0.3})
    res = analyze(m, simulate=False, grid_points=3)
    assert res["closed_loop_stable"] is False
    assert res["un_transient_peak"] == math.inf
    doc = jsonable(res)
    assert doc["un_transient_peak"] is None and doc["closed_loop_stable"] is False
    json.dumps(doc, allow_nan=False)
    assert all(c["holds_at_design"] is None for c in res["claims"])  # no transient to trade
    r = {c.id: c for c in run_checks(m)}
    assert r["m"].severity == "error" and "UNSTABLE" in r["m"].message and r["m"].status == "violated"
    assert r["l"].severity == "error" and r["l"].status == "violated"


# --------------------------------------------------------------------------- spec tables
@pytest.mark.parametrize(
    "changes,key",
    [
        ({"analysis": {"disturbance_frequency": [1.0]}}, "analysis.disturbance_frequency"),
        ({"analysis": {"disturbance_frequencies": []}}, "analysis.disturbance_frequencies"),
        ({"analysis": {"disturbance_frequencies": [1.0, -2.0]}}, "analysis.disturbance_frequencies[1]"),
        ({"analysis": {"disturbance_frequencies": [4e4]}}, "analysis.disturbance_frequencies[0]"),  # > pi/Ts
        ({"analysis": {"disturbance_frequencies": [1.0], "disturbance_amplitudes": [1.0, 2.0]}},
         "analysis.disturbance_amplitudes"),
        ({"analysis": {"grid_T": [0.1, 0.01]}}, "analysis.grid_T"),
        ({"analysis": {"grid_points": 2}}, "analysis.grid_points"),
        ({"analysis": {"sigma0": True}}, "analysis.sigma0"),
        ({"controller.filter": {"order": 1, "T": 0.01}, "analysis": {"grid_k": [0.1, 1.0]}}, "analysis.grid_k"),
        ({"requirements": {"min_phase_margin": 30.0}}, "requirements.min_phase_margin"),
        ({"requirements": {"max_un_peak": -1.0}}, "requirements.max_un_peak"),
        ({"requirements": {"min_phase_margin_deg": 200.0}}, "requirements.min_phase_margin_deg"),
    ],
)  # fmt: skip
def test_bad_analysis_tables(changes, key, write_spec, capsys):
    doc = make_spec(**changes)
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == key
    assert main(["check", str(write_spec(doc))]) == 2
    err = capsys.readouterr().err
    assert f"invalid spec: {key}:" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_requirements_pass_and_fail(write_spec, capsys):
    """Each requirement is judged on the worst of the linear and the measured figures."""
    ok = make_spec(**GAINS, **{"requirements": {"max_estimation_error_ratio": 0.25, "max_un_peak": 25.0,
                                       "min_gain_margin_db": 1.0, "min_delay_margin_s": 1e-3,
                                       "max_step_overshoot": 1.0, "min_phase_margin_deg": 30.0}})  # fmt: skip
    r = {c.id: c for c in run_checks(build_model(parse_spec(to_toml(ok).encode())))}
    reqs = {k: v for k, v in r.items() if k.startswith("req.")}
    assert len(reqs) == 6
    measured = {k: v for k, v in reqs.items() if k != "req.min_phase_margin_deg"}
    assert all(v.severity == "pass" and v.status == "measured" for v in measured.values()), measured
    # p != q: only the frozen linearisation speaks to the phase margin -- not a proof
    assert reqs["req.min_phase_margin_deg"].severity == "warning" and reqs["req.min_phase_margin_deg"].status == "unproven"
    lin = {c.id: c for c in run_checks(build_model(parse_spec(to_toml(make_spec(**GAINS, **{
        "controller.p": 3, "controller.q": 3, "requirements": {"min_phase_margin_deg": 30.0}})).encode())))}  # fmt: skip
    assert lin["req.min_phase_margin_deg"].severity == "pass" and lin["req.min_phase_margin_deg"].status == "proven"
    bad = make_spec(**GAINS, **{"requirements": {"max_un_peak": 5.0, "min_phase_margin_deg": 80.0,
                                                 "max_step_overshoot": 0.01, "min_gain_margin_db": 6.0}})  # fmt: skip
    r = {c.id: c for c in run_checks(build_model(parse_spec(to_toml(bad).encode())))}
    assert r["req.max_un_peak"].severity == "error" and "VIOLATED" in r["req.max_un_peak"].message
    assert r["req.min_phase_margin_deg"].severity == "error"
    # the linear Gf step has no overshoot for k = 2: only the measured loop violates it
    step = r["req.max_step_overshoot"]
    assert step.severity == "error" and step.data["basis"].startswith("linear Gf 0,")
    assert r["req.min_gain_margin_db"].severity == "error" and "FAILS" in r["req.min_gain_margin_db"].message
    assert main(["check", str(write_spec(bad))]) == 1


# --------------------------------------------------------------------------- designer analyze
ISSUE_KEYS = ("bandwidth_rad_s", "estimation_error_gain", "un_transient_peak", "step_overshoot", "gain_margin",
              "phase_margin_deg", "delay_margin_s", "euler_max_Ts_estimator", "euler_max_Ts_loop",
              "closed_loop_stable")  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_sim", "pneumatic_rig"])
def test_analyze_examples(name, tmp_path, capsys):
    out = tmp_path / "an"
    spec = EXAMPLES / f"{name}.toml"
    if name == "pneumatic_rig":  # the measured margins bisect the scenario up to estimator_off_at: a shorter one
        text = spec.read_text().replace("duration = 60.0", "duration = 12.0")
        text = text.replace("estimator_off_at = 30.0", "estimator_off_at = 6.0").replace("settle_time = 10.0",
                                                                                          "settle_time = 2.0")
        assert "estimator_off_at = 6.0" in text and "duration = 12.0" in text
        text = without_table(text, "uncertainty")  # the analysis' keys, on two worlds instead of ten
        spec = tmp_path / f"{name}.toml"
        spec.write_text(text)
    assert main(["analyze", str(spec), "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for k in ISSUE_KEYS:
        assert k in doc, k
    assert all(set(e) >= {"omega", "gain"} for e in doc["estimation_error_gain"])
    assert doc["closed_loop_stable"] is True and "definitions" in doc
    assert doc == json.loads((out / "analysis.json").read_text())
    for png in doc["plots"]:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(doc["plots"]) >= {"bode_gf_e.png", "tk_map.png", "pole_zero.png", "nyquist.png"}
    assert {c["id"] for c in doc["claims"]} == {"T", "k", "filter"}


def test_analyze_invalid_spec_writes_nothing(tmp_path, write_spec, capsys):
    path = write_spec(make_spec(**{"analysis": {"bogus": 1}}))
    assert main(["analyze", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "analysis.bogus" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_write_plots_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    res = analyze(linear(), simulate=False, grid_points=3)
    from designer.errors import DesignerError

    with pytest.raises(DesignerError, match="not a directory"):
        write_plots(res, f)
    assert not any(p.name.startswith(".file.") for p in tmp_path.iterdir())
