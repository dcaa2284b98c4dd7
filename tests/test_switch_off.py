"""Issue 16 item 3: the switch-off experiment of Figs. 12-13 explained (designer.studies.switch_off):
the fits against closed forms, the linearised loop against an integration of its ODE, the
decomposition's and the search's structure on short rig runs, and the report's section."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import EXAMPLES, make_spec, need_tool, one_worker, to_toml
from designer.analysis.transfer import estimator_off_feedback
from designer.laws import LAWS
from designer.model import build_model
from designer.studies import switch_off as so
from designer.spec import load_spec, parse_spec
from test_rig import rig_spec  # the rig example on a shorter scenario

#: a tiny shortened experiment: the structure, not the numbers (SHORT is what designer run uses)
TINY = {"off_at": 1.0, "duration": 5.0, "settle": 1.0}




# ---------------------------------------------------------------- the fits
def test_fit_recovers_known_coefficients():
    """Any window (here 0.6 of a period): DC + sinusoid is fitted exactly, no drift."""
    w, c0, a, b = 0.2, 0.0375, -0.031, 0.037
    t = np.arange(10.0, 28.85, 1e-3)
    f = so.fit_sinusoid(t, c0 + a * np.sin(w * t) + b * np.cos(w * t), w)
    assert f["c0"] == pytest.approx(c0, abs=1e-12) and f["a"] == pytest.approx(a, abs=1e-12)
    assert f["b"] == pytest.approx(b, abs=1e-12) and f["amplitude"] == pytest.approx(math.hypot(a, b), abs=1e-12)
    assert f["residual_rms"] < 1e-12 and f["r2"] == pytest.approx(1.0, abs=1e-12) and abs(f["drift"]) < 1e-10
    assert f["periods"] == pytest.approx(w * (t[-1] - t[0]) / (2 * math.pi))
    # e ~ c0 + amplitude sin(w t + phase)
    tt = 17.3
    direct = c0 + a * math.sin(w * tt) + b * math.cos(w * tt)
    assert c0 + f["amplitude"] * math.sin(w * tt + f["phase"]) == pytest.approx(direct)


def test_fit_is_the_fourier_projection_over_whole_periods():
    """Over whole periods of uniform samples the normal equations are diagonal: c0 = mean(e),
    a = 2 mean(e sin), b = 2 mean(e cos); a third harmonic h is orthogonal, so it leaves them and
    is the residual, RMS h/sqrt(2), R^2 = 1 - (h^2/2)/var(e)."""
    w, c0, a, b, h = 0.2, -0.0065, 0.004, -0.002, 0.001
    n, periods = 20_000, 2
    t = np.arange(n) * (periods * 2 * math.pi / w) / n
    e = c0 + a * np.sin(w * t) + b * np.cos(w * t) + h * np.sin(3 * w * t)
    f = so.fit_sinusoid(t, e, w)
    assert f["c0"] == pytest.approx(np.mean(e), abs=1e-12) == pytest.approx(c0, abs=1e-12)
    assert f["a"] == pytest.approx(2 * np.mean(e * np.sin(w * t)), abs=1e-12)
    assert f["b"] == pytest.approx(2 * np.mean(e * np.cos(w * t)), abs=1e-12)
    assert f["residual_rms"] == pytest.approx(h / math.sqrt(2), rel=1e-9)
    var = (a * a + b * b) / 2 + h * h / 2
    assert f["r2"] == pytest.approx(1 - (h * h / 2) / var, rel=1e-9)


def test_fit_dc_alone_and_drift():
    t = np.linspace(0.0, 10.0, 1001)
    f = so.fit_sinusoid(t, 0.5 + 0.0 * t, None)
    assert f["c0"] == pytest.approx(0.5) and f["amplitude"] == 0.0 and f["omega"] is None
    # a linear creep of 0.01 m over the window beside the sinusoid: drift measures it
    g = so.fit_sinusoid(t, 0.02 + 0.03 * np.sin(0.2 * t) + 0.001 * t, 0.2)
    assert g["drift"] == pytest.approx(0.01, rel=1e-9)


def test_fit_disturbance_exact():
    rng = np.random.default_rng(3)
    x, y = rng.normal(0, 0.05, 500), rng.normal(0, 0.02, 500)
    f = so.fit_disturbance(x, y, 5.8 - 547.0 * y + 7.0 * x)
    assert (f["c"], f["a_y"], f["a_x"]) == pytest.approx((5.8, -547.0, 7.0), abs=1e-9)
    assert f["r2"] == pytest.approx(1.0) and f["residual_rms"] < 1e-10


def _ntsm_feedback(p=19, q=17, rho=150.0):
    """The estimator-off feedback the ntsm_ude law's own model gives (p/q, rho as given)."""
    doc = make_spec(**{"name": "fb", "controller.p": p, "controller.q": q, "controller.rho": rho})
    return estimator_off_feedback(build_model(parse_spec(to_toml(doc).encode())))


def test_estimator_off_feedback_is_the_frozen_law():
    """tau = u_eq of (8) with e2^(p/q) ~ e2^(2-p/q) ~ e2: -(q/p) e2 - rho (e1 + e2), for either
    estimator (u_n is off); the other laws' controls are not linear so (a sign, a power of e1 or
    of sigma, PID's integral state): none."""
    assert _ntsm_feedback() == pytest.approx((150.0, 17 / 19 + 150.0), rel=1e-15)
    assert _ntsm_feedback(p=7, q=5, rho=3.0) == pytest.approx((3.0, 5 / 7 + 3.0), rel=1e-15)
    for law in (k for k, lw in LAWS.items() if lw.defaults and k != "ntsm_ude"):
        doc = make_spec(name="fb", controller={"law": law, **LAWS[law].defaults})
        assert estimator_off_feedback(build_model(parse_spec(to_toml(doc).encode()))) is None


def test_predict_is_the_linear_loop():
    """predict's DC and amplitude against the ODE it stands for, integrated to its periodic state:
    e1'' + (q/p + rho - a_y) e1' + (rho - a_x) e1 = c + a_y xd' + a_x xd, xd = A sin(w t)."""
    from scipy.integrate import solve_ivp

    p, q, rho = 19, 17, 150.0
    wf = {"c": 5.8, "a_y": -547.0, "a_x": 7.0}
    w, amp = 0.2, 0.08
    d = q / p + rho - wf["a_y"]
    k = rho - wf["a_x"]

    def rhs(t, s):
        xd, xd1 = amp * math.sin(w * t), amp * w * math.cos(w * t)
        return [s[1], wf["c"] + wf["a_y"] * xd1 + wf["a_x"] * xd - d * s[1] - k * s[0]]

    t = np.linspace(60.0, 60.0 + 2 * math.pi / w, 4001)
    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], method="Radau", t_eval=t, rtol=1e-10, atol=1e-13)
    f = so.fit_sinusoid(sol.t, sol.y[0], w)
    pred = so.predict(wf, _ntsm_feedback(p, q, rho), w, amp)
    assert pred["dc"] == pytest.approx(f["c0"], rel=1e-6)
    assert pred["amplitude"] == pytest.approx(f["amplitude"], rel=1e-6)
    assert so.predict(wf, None, w, amp) is None  # a law without a linear estimator-off feedback


def test_required_a_y_gives_the_target_amplitude():
    feedback, w, amp, target = _ntsm_feedback(), 0.2, 0.08, 0.0016
    p = so.predict({"c": 5.8, "a_y": -547.0, "a_x": 7.0}, feedback, w, amp, target)
    req = p["a_y_required_a_x_zero"]
    assert req < 0
    at = so.predict({"c": 0.0, "a_y": req, "a_x": 0.0}, feedback, w, amp)["amplitude"]
    assert at == pytest.approx(target, rel=1e-9)
    # with a_x = 7, a_y = 0 the sinusoid is A a_x/|rho - a_x - w^2 + j w (rho + q/p)|
    alone = amp * 7.0 / abs(complex(150.0 - 7.0 - w * w, w * (150.0 + 17 / 19)))
    assert p["amplitude_a_y_zero"] == pytest.approx(alone, rel=1e-12)
    assert (p["a_y_required"] is None) == (alone > target)


def test_reference_frequency():
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    assert so.reference_frequency(spec) == pytest.approx(0.2)
    # no single sin/cos frequency in the expression: the spectrum's peak of the samples
    ts = 1e-2
    t = np.arange(0, 200, ts)
    const = SimpleNamespace(reference=spec.simulation.reference * 0 + 1, t=spec.simulation.t)
    multi = SimpleNamespace(simulation=const)
    assert so.reference_frequency(multi, np.sin(0.7 * t), ts) == pytest.approx(0.7, rel=0.01)
    assert so.reference_frequency(multi, np.ones_like(t), ts) is None


def test_terms_come_from_the_model_and_the_local_table(monkeypatch):
    defaults = {"f_coulomb": 8.0, "beta": 30.0, "a_leak": 1.5e-7, "tau_valve": 3e-3, "rod": 0.01, "pa0": 3.5e5,
                "pb0": 4e5, "dead_a": 1e-5, "dead_b": 1e-5, "v_centre": 5.0, "io_valve_centre": 5.0, "c_leak": 4e-11}
    loop = SimpleNamespace(world_defaults=defaults, world_names=list(defaults), sample_time=1e-4)
    monkeypatch.setattr(so._rig, "TERMS", {"seal_leakage": {"c_leak": 0.0},
                                           "paired": ("a documented term", {"beta": lambda v: 0.5 * v["beta"]})})
    table, source = so.terms(loop)
    assert "TERMS" in source
    assert table["seal_leakage"] == ("seal_leakage", {"c_leak": 0.0}, "TERMS")
    assert table["paired"] == ("a documented term", {"beta": 15.0}, "TERMS")
    # the base terms the model's TERMS does not name, from the parameters the loop has
    assert {"dry_friction", "viscous_friction", "spool_leakage", "valve_dynamics", "area_asymmetry", "dead_volumes",
            "valve_null_offset"} <= set(table)  # fmt: skip
    assert table["spool_leakage"][1] == {"a_leak": pytest.approx(1.5e-10)}
    assert table["valve_dynamics"][1] == {"tau_valve": 1e-4}  # no valve_freq in this loop
    assert table["valve_null_offset"][1] == {"v_centre": 5.0}
    monkeypatch.setattr(so._rig, "TERMS", {})
    assert set(so.terms(loop)[0]) == set(so.local_terms(defaults, 1e-4))


def test_no_document_without_the_rig():
    """The nominal plant (examples/paper_sim.toml) gets nothing and pays nothing: explain returns
    before it looks at the loop or the log."""
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    assert so.explain(spec, None, None, None) is None


# ---------------------------------------------------------------- on the rig model (C loop)
@pytest.fixture(scope="module")
def rig_loop():
    need_tool("gcc")
    from designer.engine import Loop

    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    return spec, Loop(spec)


@pytest.fixture(scope="module")
def decomposition(rig_loop):
    spec, loop = rig_loop
    return so.decompose(spec, loop, 0.2, TINY)


def _finite_or_diverged(v):
    if v["diverged_at"] is not None:
        return v["dc"] is None
    return all(math.isfinite(v[k]) for k in ("dc", "amplitude", "r2", "drift", "e1_rms_with_estimator"))


@one_worker("decomposition")
@pytest.mark.slow
def test_decomposition_structure(decomposition):
    d = decomposition
    full = d["full"]
    assert full["diverged_at"] is None and full["dc"] != 0.0 and math.isfinite(full["dc"])
    assert full["amplitude"] > 0 and full["tracks_with_estimator"]
    active = [r for r in d["terms"] if r["status"] == "active"]
    assert active and {r["status"] for r in d["terms"]} <= {"active", "inactive", "skipped"}
    assert {r["term"] for r in d["terms"]} >= set(getattr(so._rig, "TERMS", {}) or {})  # every model term is listed
    for r in active:
        for key in ("off", "alone"):
            v = r[key]
            assert _finite_or_diverged(v), (r["term"], key, v)
            if v["dc"] is not None:
                assert v["dc_change"] == pytest.approx(v["dc"] - full["dc"])
                assert v["amplitude_change"] == pytest.approx(v["amplitude"] - full["amplitude"])
    assert _finite_or_diverged(d["core"])
    assert d["runs"] == 2 + 2 * len(active)
    text = so.format_switch_off({"omega": 0.2, "paper_dc": so.PAPER_DC, "fit": None, "decomposition": d})
    assert "full model" in text and f"{active[0]['term']} off" in text


@pytest.mark.slow
def test_search_structure(rig_loop, monkeypatch):
    spec, loop = rig_loop
    monkeypatch.setattr(so, "SEARCH_AXES", {"io_valve_gain": (1.0,), "f_coulomb": (1.0,)})
    monkeypatch.setattr(so, "BEYOND_GAINS", (2.0,))
    monkeypatch.setattr(so, "SOLVE_BEST", 1)
    s = so.search(spec, loop, 0.2, TINY)
    d = loop.world_defaults
    assert len(s["grid"]) == 2
    assert s["grid"][0]["params"] == {"io_valve_gain": pytest.approx(d["io_valve_gain"]),
                                      "f_coulomb": pytest.approx(d["f_coulomb"])}  # fmt: skip
    assert s["grid"][1]["params"] == {"io_valve_gain": pytest.approx(2.0 * d["io_valve_gain"])}
    assert isinstance(s["reproduced"], bool) and s["runs"] == 2 + len(s["solved"])
    if s["grid"][0]["tracks_with_estimator"]:
        assert 1 <= len(s["solved"]) <= 3  # the secant on the valve's null offset
        last = s["solved"][-1]
        lo, hi = so.NULL_OFFSET_RANGE
        assert lo <= last["null_offset"] <= hi
        assert last["params"]["v_centre"] == pytest.approx(loop.world_defaults["io_valve_centre"] + last["null_offset"])
    assert s["best"] is None or s["best_score"] >= 0
    text = so.format_switch_off({"omega": 0.2, "paper_dc": so.PAPER_DC, "fit": None, "search": s})
    assert text.count("reproduced:") == 1


@one_worker("decomposition")
@pytest.mark.slow
def test_simulate_and_report_carry_it(tmp_path, decomposition):
    """simulate's metrics on the rig carry the fits (the decomposition only when asked), and the
    report has the section."""
    need_tool("gcc")
    from designer.app.report import write_report
    from designer.studies.switch_off_section import SWITCH_OFF_TITLE
    from designer.sim import simulate

    spec = rig_spec()
    doc = simulate(spec, out_dir=tmp_path / "sim", python_check=False, reference=False, progress=False,
                   figures_on=False, checks=False, studies=(so.study(),))  # fmt: skip
    so_doc = doc["switch_off_decomposition"]
    assert "decomposition" not in so_doc and "search" not in so_doc  # decompose=False: the fits alone
    f = so_doc["fit"]["e1_without_estimator"]
    assert f["window"][0] == pytest.approx(2.5) and math.isfinite(f["c0"]) and so_doc["omega"] == pytest.approx(0.2)
    assert set(so_doc["fit"]["disturbance"]) == {"with_estimator", "without_estimator"}
    assert (tmp_path / "sim" / "metrics.json").read_text().count('"switch_off_decomposition"') == 1
    so_doc["decomposition"] = decomposition
    path = write_report(tmp_path, spec, "rig", [], sim=doc)
    html = path.read_text()
    assert SWITCH_OFF_TITLE in html and "full model" in html and "DC [m]" in html


def test_decomposition_cost_is_bounded_at_a_fine_sample_time():
    """At Ts = 1e-5 the ~80 runs of 25 s would take 5e6 plant steps each: refused with the reason,
    before any run (no loop is needed), and the report's text says so."""
    text = (EXAMPLES / "pneumatic_rig.toml").read_text().replace("sample_time = 1.0e-4", "sample_time = 1.0e-5")
    text = text.replace("duration = 60.0", "duration = 4.0").replace("estimator_off_at = 30.0", "estimator_off_at = 2.0")
    text = text.replace("settle_time = 10.0", "settle_time = 0.5")
    spec = parse_spec(text.encode())
    assert spec.sample_time == 1e-5
    steps = so.SHORT["duration"] / 1e-5 * spec.simulation.plant_substeps
    assert steps > so.MAX_RUN_PLANT_STEPS
    why = so.over_budget(spec)
    assert why is not None and f"{steps:.3g}" in why
    assert so.over_budget(rig_spec()) is None  # the example's Ts: 5e5 steps a run
    cols = ("t", "e1", "x", "y", "w", "xd")
    t = np.arange(0.0, 4.0, 1e-3)
    log = np.column_stack([t, 0.01 * np.sin(0.2 * t), 0.08 * np.sin(0.2 * t), 0.016 * np.cos(0.2 * t),
                           np.zeros_like(t), 0.08 * np.sin(0.2 * t)])  # fmt: skip
    doc = so.explain(spec, None, cols, log, decompose_terms=True)
    assert doc["not_run"] == why and "decomposition" not in doc and "search" not in doc
    assert why in so.format_switch_off(doc)
