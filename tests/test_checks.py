"""Every check on passing and failing specs, against independently derived values."""

import math

import numpy as np
import pytest
import sympy as sp

from conftest import EXAMPLE_CHECKS, EXAMPLES, example_checks, make_spec, to_toml
from designer.checks import CheckResult, run_checks, worst
from designer.checks.ntsm_ude import euler_bound_gf
from designer.cli import main
from designer.symbolic.filters import lowpass, realize, s, transfer
from designer.symbolic.lti import hurwitz_conditions
from designer.model import build_model
from designer.spec import load_spec, parse_spec

#: (dom), the step defined on verify's inputs, sits between the linear claim (l) and the measured loop
IDS = ["a", "g0", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "dom", "l.sim", "est"]
#: the frequency-response checks appended after them (designer/analysis/checks.py)
ANALYSIS_IDS = ["fr", "m", "df"]
#: the examples are tuned on the measured loop: no warning (the paper's claims are judged by
#: designer claims, not here); the rig states its accepted cycle as a requirement
EXPECTED_WARNINGS = {"paper_sim": set(), "pendulum": set(), "pneumatic_rig": set()}
#: the checks an example fails as shipped: none -- the rig states the band it holds on every
#: world it declares (5 mm; the 2 mm band fails on its own model, tests/test_verdicts.py)
EXPECTED_ERRORS = {}
EXPECTED_REQUIREMENTS = {"pneumatic_rig": ["req.max_limit_cycle_amplitude"]}


def results_for(doc):
    spec = parse_spec(to_toml(doc).encode())
    return {r.id: r for r in run_checks(build_model(spec))}


#: the examples whose law is written in the spec: their checks are (a), (g0), the derived sigma'
#: (c.sigma), the Lyapunov claim where the spec states one (c.V) and the measured ones, (dom)
#: first; the
#: chattering first-order sliding mode holds a cycle of 1e-4, within the absolute cycle bound (a
#: tenth of its 0.01 settling band): (l.sim) passes
CUSTOM_EXAMPLES = {"custom_fosm": (["a", "g0", "c.sigma", "c.V", "dom", "l.sim", "est", "m"], set()),
                   "custom_ntsm_ude": (["a", "g0", "c.sigma", "dom", "l.sim", "est", "m"], set()),
                   "super_twisting": (["a", "g0", "c.sigma", "dom", "l.sim", "est", "m"], set())}  # fmt: skip
NTSM_EXAMPLES = [p for p in sorted(EXAMPLES.glob("*.toml")) if p.stem not in CUSTOM_EXAMPLES]


@EXAMPLE_CHECKS
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CUSTOM_EXAMPLES))
def test_custom_examples_checks(name):
    ids, warned = CUSTOM_EXAMPLES[name]
    res = example_checks(name)
    assert [r.id for r in res] == ids
    assert {r.id for r in res if r.severity == "warning"} == warned, [(r.id, r.message) for r in res]
    assert all(r.severity == "pass" for r in res if r.id not in warned)


@EXAMPLE_CHECKS
@pytest.mark.slow
@pytest.mark.parametrize("path", NTSM_EXAMPLES, ids=lambda p: p.stem)
def test_examples_pass_every_check(path):
    spec = load_spec(path)
    res = example_checks(path.stem)
    assert [r.id for r in res] == IDS + ANALYSIS_IDS + EXPECTED_REQUIREMENTS.get(path.stem, []) + (
        ["dif"] if spec.differentiator else [])
    failing = EXPECTED_ERRORS.get(path.stem, set())
    errors = {r.id: r.message for r in res if r.severity == "error"}
    assert set(errors) == failing, errors
    assert all(r.severity == "pass" for r in res if r.id in IDS and r.id not in failing), [
        (r.id, r.message) for r in res if r.severity != "pass"]
    warned = {r.id for r in res if r.severity == "warning"}
    assert warned == EXPECTED_WARNINGS[path.stem], [(r.id, r.message) for r in res if r.severity != "pass"]


@pytest.mark.slow
def test_linear_case_p_equals_q():
    doc = make_spec(**{"controller.p": 3, "controller.q": 3, "controller.rho": 2.0,
                       "controller.filter.k": 0.5})  # fmt: skip
    r = results_for(doc)
    assert r["j"].severity == "warning" and "linear surface" in r["j"].message
    assert r["f"].severity == "warning"
    assert r["l"].severity == "pass"
    # independently, with the surface gain beta: e1' = e2, sigma = e1 + beta e2 = (1 + beta s) e1,
    # u_eq = -e2/beta - rho sigma, so sigma' = beta (-rho sigma + u_n), u_n = -rho sigma/(T^2 s^2 + 2Tks):
    # s (T^2 s^2 + 2Tks) = -beta rho (T^2 s^2 + 2Tks + 1); Routh on the cubic: 4k^2 + 2kT beta rho > 1
    rho, T, k, beta = sp.symbols("rho T k beta", positive=True)
    names = {"rho": rho, "T": T, "k": k, "s": s, "beta": beta}
    cubic = T**2 * s**3 + (2 * T * k + beta * rho * T**2) * s**2 + 2 * T * k * beta * rho * s + beta * rho
    char = sp.sympify(r["l"].data["characteristic_polynomial"], locals=names)
    ratio = sp.cancel(char / ((beta * s + 1) * cubic))  # the same polynomial up to its normalisation
    assert s not in ratio.free_symbols and ratio != 0
    conds = [sp.sympify(c, locals=names) for c in r["l"].data["hurwitz_conditions"]]
    assert any(sp.simplify(c - (4 * k**2 + 2 * k * T * beta * rho - 1)) == 0 for c in conds)


@pytest.mark.slow
def test_linear_case_unstable_is_error(write_spec, tmp_path, capsys):
    # 4k^2 + 2kT rho = 0.36 + 0.012 < 1: the loop with the estimator is provably unstable
    doc = make_spec(**{"controller.p": 3, "controller.q": 3, "controller.rho": 2.0,
                       "controller.filter.k": 0.3})  # fmt: skip
    r = results_for(doc)
    assert r["l"].severity == "error" and "UNSTABLE" in r["l"].message
    path = write_spec(doc)
    assert main(["check", str(path)]) == 1
    assert main(["generate", str(path), "--out", str(tmp_path / "out")]) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_paper_text_gains_limit_cycle():
    # the measurement: rho = 2, T = 0.01, k = 0.5, p/q = 5/3 does not converge: an error
    doc = make_spec(**{"controller.rho": 2.0, "controller.filter.T": 0.01, "controller.filter.k": 0.5,
                       "check.duration": 30.0})  # fmt: skip
    r = results_for(doc)["l.sim"]
    assert r.severity == "error" and r.status == "violated"
    amps = [run["amplitude"] for run in r.data["runs"]]
    assert min(amps) > 0.05  # about 0.19 in e1
    # rho = 50 settles into a limit cycle of order 5e-3, not convergence: an error too
    doc = make_spec(**{"controller.rho": 50.0, "controller.filter.T": 0.01, "controller.filter.k": 0.5,
                       "check.duration": 30.0})  # fmt: skip
    r = results_for(doc)["l.sim"]
    assert r.severity == "error"
    amps = [run["amplitude"] for run in r.data["runs"] if run["kind"] == "limit cycle"]
    assert amps and all(1e-3 < a < 1e-2 for a in amps)


@pytest.mark.slow
def test_ts_above_euler_bound_is_error(write_spec, capsys):
    doc = make_spec(**{"controller.filter.T": 1e-4, "controller.filter.k": 0.5})  # 2kT = 1e-4 = Ts
    r = results_for(doc)
    assert r["k"].severity == "error"
    assert main(["check", str(write_spec(doc))]) == 1


@pytest.mark.slow
def test_first_order_filter():
    doc = make_spec(**{"controller.filter": {"order": 1, "T": 0.01}})
    r = results_for(doc)
    assert r["g"].severity == "pass" and "(23)" in r["g"].title
    assert r["h"].severity == "pass" and "Typo in the source" in r["h"].message
    assert r["k"].data["euler_max_Ts_filter"] == pytest.approx(0.02)  # Ts < 2T


@pytest.mark.slow
def test_g_vanishing_in_the_operating_range_is_an_error():
    # cos(x) = 0 at x = pi/2, inside |x| <= input_max: the step would fault there
    doc = make_spec(**{"plant.g": "cos(x)"})
    r = results_for(doc)
    assert r["g0"].severity == "error" and r["g0"].status == "violated"
    assert r["a"].severity == "pass"


@pytest.mark.slow
def test_g_not_provably_nonzero():
    # exp(x) - x > 0 everywhere, but the interval enclosure over |x| <= 1e3 holds 0 and the grid
    # finds no zero: neither proven nor violated
    doc = make_spec(**{"plant.g": "exp(x/100) - x/100"})
    r = results_for(doc)
    assert r["g0"].severity == "warning" and r["g0"].status == "unproven"


@pytest.mark.slow
def test_pendulum_compensation():
    doc = make_spec(**{"plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
                       "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}})  # fmt: skip
    r = results_for(doc)
    assert r["a"].severity == "pass" and r["g0"].severity == "pass"


@pytest.mark.slow
def test_near_two_warns():
    doc = make_spec(**{"controller.p": 19, "controller.q": 11})  # 2 - p/q = 3/11 > 1/5: still fine
    assert results_for(doc)["j"].severity == "pass"
    doc = make_spec(**{"controller.p": 37, "controller.q": 19})  # 2 - p/q = 1/19
    assert results_for(doc)["j"].severity == "warning"


@pytest.mark.parametrize("k", [0.3, 0.5, 1.0, 2.0, 5.0])
def test_euler_bound_matches_eigenvalues(k):
    """The symbolic bound of Gf (24) against bisection on the spectral radius of I + Ts*A."""
    T = 0.01
    Ts_, Ks = sp.symbols("T k", positive=True)
    filt = lowpass(2, Ts_, Ks)
    bounds = euler_bound_gf(filt)
    b = float((bounds["k<=1"] if k <= 1 else bounds["k>1"]).subs({Ts_: T, Ks: k}))
    closed = 2 * k * T if k <= 1 else 2 * T / (k + math.sqrt(k * k - 1))
    assert b == pytest.approx(closed, rel=1e-14)
    A = np.array([[0.0, 1.0], [-1 / T**2, -2 * k / T]])
    rad = lambda h: max(abs(np.linalg.eigvals(np.eye(2) + h * A)))  # noqa: E731
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rad(mid) < 1 else (lo, mid)
    assert lo == pytest.approx(closed, rel=1e-6)


def test_first_order_bound():
    T = sp.Symbol("T", positive=True)
    assert sp.simplify(euler_bound_gf(lowpass(1, T))["any"] - 2 * T) == 0


def test_hurwitz_cubic():
    a, b, c = sp.symbols("a b c", positive=True)
    conds = hurwitz_conditions(s**3 + a * s**2 + b * s + c, s)
    assert any(sp.simplify(x - (a * b - c)) == 0 for x in conds)


@pytest.mark.parametrize("order", [1, 2])
def test_realization_transfer(order):
    T, k = sp.symbols("T k", positive=True)
    f = lowpass(order, T, k)
    A, B, C, D = realize(f.gf)
    assert sp.simplify(transfer(A, B, C, D) - f.gf) == 0
    assert list(C) == [1] + [0] * (order - 1)  # first state is the filter output, w_hat


@pytest.mark.parametrize("severities, expected", [
    ((), "pass"), (("pass", "pass"), "pass"), (("pass", "warning"), "warning"), (("warning", "pass"), "warning"),
    (("pass", "error", "warning"), "error"), (("error",), "error"), (("warning", "warning"), "warning"),
])  # fmt: skip
def test_severity_ordering(severities, expected):
    status = {"pass": "proven", "warning": "measured", "error": "violated"}
    assert worst([CheckResult(f"x{i}", "t", s, "m", status=status[s]) for i, s in enumerate(severities)]) == expected
