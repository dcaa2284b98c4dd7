"""The measured battery and the grades (issue: the real loop is the judge).

References are independent of the tool's engine: a closed loop written here from the paper's
equations (5), (7), (8), (11), (13), (24) in plain Python, synthetic signals for the classifier,
and verdicts recomputed from raw logs by the criterion docs/checks.md states.
"""

import json
import math

import numpy as np
import pytest

from conftest import EXAMPLE_CHECKS, EXAMPLES, example_checks, make_spec, one_worker, to_toml, without_table
from designer.checks import EARNED, CheckResult, run_checks
from designer.cli import main
from designer.measured.battery import fundamental
from designer.measured.classify import classify
from designer.model import build_model
from designer.spec import load_spec, parse_spec


def spec_of(**changes):
    return parse_spec(to_toml(make_spec(**changes)).encode())


def paper_sim(**gains):
    """examples/paper_sim.toml with gains replaced (text substitution keeps every other line)."""
    text = (EXAMPLES / "paper_sim.toml").read_text()
    for key, value in gains.items():
        lines = [ln for ln in text.splitlines() if ln.split("=")[0].strip() == key]
        assert len(lines) == 1, key
        text = text.replace(lines[0], f"{key} = {value!r}")
    return text


# --------------------------------------------------------------------------- an independent loop
def sig(v, a):
    return math.copysign(abs(v) ** a, v) if v != 0.0 else 0.0


def paper_loop(n, ts, p, q, rho, T, k, u_lim, x0, y0, xd_fn, w_fn, log_every=1):
    """The proposed law (5), (7), (8), (11) with (24) realised as w_hat'' and its anti-windup
    input, around x' = y, y' = u + w, forward Euler at Ts; returns t, e1, w, w_hat arrays."""
    a = p / q
    x, y, z0, z1 = x0, y0, 0.0, 0.0
    out = np.empty((n, 4))
    for i in range(n):
        t = i * ts
        xd, xd1, xd2 = xd_fn(t)
        e1, e2 = x - xd, y - xd1
        sigma = e1 + sig(e2, a)
        u_eq = -(q / p) * sig(e2, 2 - a) - rho * sigma
        w_hat = z0
        tau = u_eq - w_hat
        u = min(max(tau + xd2, -u_lim), u_lim)
        v = -(q / p) * sig(e2, 2 - a) - (u - xd2)  # rho sigma - u_n with the applied u
        w = w_fn(t)
        out[i] = (t, e1, w, w_hat)
        z0, z1 = z0 + ts * z1, z1 + ts * (v - z0 - 2 * T * k * z1) / T**2
        x, y = x + ts * y, y + ts * (u + w)
    return out


def fit_amplitude(t, v, omega):
    """|c| of v ~ c1 sin + c2 cos + c0, by the normal equations (not the tool's lstsq)."""
    S, C, one = np.sin(omega * t), np.cos(omega * t), np.ones_like(t)
    M = np.array([[S @ S, S @ C, S @ one], [C @ S, C @ C, C @ one], [one @ S, one @ C, one @ one]])
    c = np.linalg.solve(M, np.array([S @ v, C @ v, one @ v]))
    return math.hypot(c[0], c[1])


@pytest.fixture(scope="module")
def k1_analysis(tmp_path_factory):
    """analyze --json of examples/paper_sim.toml with k = 1 (module scope: it is slow)."""
    d = tmp_path_factory.mktemp("k1")
    spec_path = d / "k1.toml"
    # at 1 rad/s, amplitude 1, the setting of issue 10's finding (the default test signal is now
    # the scenario's own sinusoids: 2 and 5 rad/s)
    spec_path.write_text(paper_sim(k=1.0) + "\n[requirements]\nmax_estimation_error_ratio = 0.05\n"
                         "\n[analysis]\ndisturbance_frequencies = [1.0]\n")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["analyze", str(spec_path), "--out", str(d / "out"), "--json"]) == 0
    return json.loads(buf.getvalue()), spec_path


@one_worker("k1_analysis")
@pytest.mark.slow
def test_measured_gain_matches_an_independent_loop(k1_analysis):
    """Battery (b): the fundamental of w - w_hat at 1 rad/s after 3 periods of transient, over 3
    periods, in regulation from rest -- the tool's figure within 10 % of the loop above."""
    doc, path = k1_analysis
    g = load_spec(path).gains
    e = doc["estimation_error_gain"][0]
    omega, amp = e["omega"], e["disturbance_amplitude"]
    period = 2 * math.pi / omega
    ts = 1e-4
    n = int(round(6 * period / ts))
    log = paper_loop(n, ts, g["p"], g["q"], g["rho"], g["T"], g["k"], 100.0, 0.0, 0.0, lambda t: (0.0, 0.0, 0.0),
                     lambda t: amp * math.sin(omega * t))  # fmt: skip
    m = int(round(3 * period / ts))
    t, w, w_hat = log[-m:, 0], log[-m:, 2], log[-m:, 3]
    ref = fit_amplitude(t, w - w_hat, omega) / amp
    assert e["measured_gain"] == pytest.approx(ref, rel=0.10)
    assert e["linear_gain"] == e["gain"]
    # the measured error is not the linear one: that is the point of measuring it
    assert e["measured_gain"] > 1.3 * e["linear_gain"]


@one_worker("k1_analysis")
@pytest.mark.slow
def test_scenario_estimation_error_matches_an_independent_loop(k1_analysis):
    """Battery (d): paper_sim's scenario (sin t, multi-sine w, x(0) = 0.5) on the nominal plant;
    max|w - w_hat|/max|w| over the second half within 10 %; a 0.05 requirement fails on it."""
    doc, path = k1_analysis
    g = load_spec(path).gains
    ts, n = 1e-4, int(round(20.0 / 1e-4))
    log = paper_loop(n, ts, g["p"], g["q"], g["rho"], g["T"], g["k"], 100.0, 0.5, 0.0,
                     lambda t: (math.sin(t), math.cos(t), -math.sin(t)),
                     lambda t: 0.5 + 0.5 * math.sin(2 * t) + 0.3 * math.sin(5 * t))  # fmt: skip
    half = log[n // 2 :]
    ref = np.max(np.abs(half[:, 2] - half[:, 3])) / np.max(np.abs(half[:, 2]))
    assert doc["estimation_error_scenario"] == pytest.approx(ref, rel=0.10)
    req = {r["name"]: r for r in doc["requirements"]}["max_estimation_error_ratio"]
    assert not req["ok"] and req["value"] >= ref * 0.9 and req["status"] == "measured"
    # the linear figure alone would have passed it
    assert max(e["gain"] for e in doc["estimation_error_gain"]) < 0.05


@one_worker("k1_analysis")
@pytest.mark.slow
def test_measured_margins_and_map_keys(k1_analysis):
    doc, _ = k1_analysis
    for key in ("gain_margin_measured_lower", "gain_margin_measured_upper", "delay_margin_measured_s",
                "estimation_error_scenario"):  # fmt: skip
        assert key in doc
    grid = doc["tk_map"]
    verdicts = {p["verdict"] for p in grid["points"]}
    assert verdicts <= {"converges", "cycles", "diverges"} and "cycles" in verdicts
    assert grid["pareto_measured"] and all(grid["points"][i]["verdict"] == "converges" for i in grid["pareto_measured"])


# --------------------------------------------------------------------------- the classifier
def test_classify_synthetic_signals():
    ts = 1e-3
    t = np.arange(30000) * ts
    assert classify(np.exp(-t), ts, 1.0, 1e-4).kind == "converged"
    cyc = classify(0.2 * np.sin(2 * math.pi * 3.0 * t), ts, 1.0, 1e-4)
    assert cyc.kind == "limit cycle" and cyc.amplitude == pytest.approx(0.2, rel=1e-3)
    assert cyc.frequency_hz == pytest.approx(3.0, rel=0.02)
    assert classify(1e-3 * np.exp(0.3 * t) * np.sin(20 * t), ts, 1.0, 1e-4).kind == "growing"
    assert classify(np.full_like(t, 0.3), ts, 1.0, 1e-4).kind == "stalled"
    slow = classify(0.1 * np.exp(-0.2 * t) * np.sin(7 * t), ts, 1.0, 1e-4)
    assert slow.kind == "decaying"
    bad = t.copy()
    bad[-1] = np.nan
    assert classify(bad, ts, 1.0, 1e-4).kind == "diverges"


def test_fundamental_is_exact_on_a_sinusoid():
    t = np.linspace(0, 37.3, 20001)
    v = 0.7 * np.sin(1.3 * t + 0.4) + 2.0
    assert fundamental(t, v, 1.3) == pytest.approx(0.7, rel=1e-9)


# --------------------------------------------------------------------------- grades
def test_a_pass_needs_an_earned_status():
    with pytest.raises(ValueError):
        CheckResult("x", "t", "pass", "m", status="unproven")
    with pytest.raises(ValueError):
        CheckResult("x", "t", "pass", "m", status="violated")
    assert CheckResult("x", "t", "warning", "m", status="unproven").status == "unproven"


@EXAMPLE_CHECKS
@pytest.mark.slow
def test_no_shipped_check_passes_unproven():
    for name, results in ((p.stem, example_checks(p.stem)) for p in sorted(EXAMPLES.glob("*.toml"))):
        for r in results:
            if r.severity == "pass":
                assert r.status in EARNED, (name, r.id, r.status)
        by_id = {r.id: r for r in results}
        spec = load_spec(EXAMPLES / f"{name}.toml")
        if spec.law != "ntsm_ude":  # (l) and (l.sim) are the paper law's; a custom law has c.V
            continue
        if spec.gains["p"] != spec.gains["q"]:
            assert by_id["l"].status == "measured", (name, by_id["l"].message)
        # measured on every declared world: the rig too, now that it states the 5 mm band it holds
        # (the old 2 mm design, violated on its own model, is tests/test_verdicts.py's failing case)
        assert by_id["l.sim"].status == "measured", (name, by_id["l.sim"].message)


@pytest.mark.slow
def test_check_json_has_a_status_per_entry(capsys):
    assert main(["check", str(EXAMPLES / "paper_sim.toml"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert all(c["status"] in ("proven", "measured", "unproven", "violated", "not_applicable") for c in doc["checks"])


# --------------------------------------------------------------------------- refused designs
CYCLING = [
    pytest.param({"rho": 2.0, "T": 0.01, "k": 0.5}, 0.19, id="rho2-k0.5"),
    pytest.param({"rho": 50.0, "T": 0.01, "k": 0.5}, 4.7e-3, id="rho50-k0.5"),
    pytest.param({"rho": 20.0, "T": 0.01, "k": 1.0}, None, id="rho20-k1"),  # variants no issue named
    pytest.param({"p": 37, "q": 19, "rho": 50.0, "T": 0.01}, 5.4e-3, id="p37-q19"),
]


@pytest.mark.slow
@pytest.mark.parametrize("gains,amplitude", CYCLING)
def test_generate_refuses_a_measured_limit_cycle(tmp_path, capsys, gains, amplitude):
    spec = tmp_path / "cyc.toml"
    spec.write_text(paper_sim(**gains))
    out = tmp_path / "out"
    assert main(["generate", str(spec), "--out", str(out)]) == 1
    assert not out.exists() and not list(tmp_path.glob(".out*"))
    err = capsys.readouterr().err
    line = next(ln for ln in err.splitlines() if "(l.sim) closed loop, measured" in " ".join(ln.split()))
    assert "error" in line and "LIMIT CYCLE" in line
    if amplitude is not None:  # the cycle is named with its measured amplitude
        amps = [float(a) for a in __import__("re").findall(r"amplitude ([0-9.e-]+)", line)]
        assert amps and max(amps) == pytest.approx(amplitude, rel=0.1)


@pytest.mark.slow
def test_a_stated_cycle_amplitude_accepts_a_bounded_cycle(tmp_path):
    text = paper_sim(rho=50.0, T=0.01, k=0.5)
    ok = {r.id: r for r in run_checks(build_model(parse_spec(
        (text + "\n[requirements]\nmax_limit_cycle_amplitude = 1e-2\n").encode())))}  # fmt: skip
    assert ok["l.sim"].severity == "pass" and "within" in ok["l.sim"].message
    assert ok["req.max_limit_cycle_amplitude"].severity == "pass"
    tight = {r.id: r for r in run_checks(build_model(parse_spec(
        (text + "\n[requirements]\nmax_limit_cycle_amplitude = 1e-3\n").encode())))}  # fmt: skip
    assert tight["l.sim"].severity == "error" and tight["req.max_limit_cycle_amplitude"].severity == "error"


@pytest.mark.slow
def test_examples_still_generate(tmp_path):
    # every shipped example generates: the rig states the band it holds (5 mm, its cycle and its
    # differentiator's errors in [requirements]) on every world it declares; the old 2 mm design,
    # which generate refuses, is kept as a failing case in tests/test_verdicts.py
    refused = set()
    for p in sorted(EXAMPLES.glob("*.toml")):
        assert main(["generate", str(p), "--out", str(tmp_path / p.stem)]) == (1 if p.stem in refused else 0), p


# --------------------------------------------------------------------------- the rig's margin
@pytest.mark.slow
def test_rig_gain_margin_brackets_the_boundary():
    """gain_margin_measured_upper on the rig model: at 0.9x the loop tracks within the settling
    band at the end of the run, at 1.1x it does not -- judged here from the raw logs."""
    from designer.engine import Loop
    from designer.measured.margins import scenario_margins

    # the rig hunts (stick-slip) with |e1| up to ~3.5 mm: against the example's 2 mm band the
    # nominal point itself fails, and there is no margin (before, the search assumed it held and
    # bisected next to 1); against a 5 mm band it holds and the upper margin is a boundary
    text = (EXAMPLES / "pneumatic_rig.toml").read_text()
    shipped = "settling_band = 0.005"  # the example states the 5 mm band it holds
    assert text.count(shipped) == 1
    for band_text, nominal in (("settling_band = 0.002", False), (shipped, True)):
        spec = parse_spec(text.replace(shipped, band_text).encode())
        assert spec.simulation.settling_band == float(band_text.split("=")[1])
        loop = Loop(spec)
        sim = spec.simulation
        n = loop.samples(sim.estimator_off_at)
        band = sim.settling_band

        def tail(c):
            log = loop.run(n, cols=("t", "x", "xd"), world={"input_gain": c})
            e1 = log[:, 1] - log[:, 2]
            return len(log) == n and float(np.max(np.abs(e1[-n // 10 :]))) <= band

        assert tail(1.0) is nominal
        found = scenario_margins(spec, loop).all()
        assert found["nominal_holds"] is nominal
        if not nominal:
            assert (found["gain_margin_measured_lower"], found["gain_margin_measured_upper"],
                    found["delay_margin_measured_s"], found["bracket_upper"]) == (1.0, 1.0, 0.0, None)  # fmt: skip
            continue
        up = found["gain_margin_measured_upper"]
        assert up is not None and 1.0 < up < 100.0
        assert tail(0.9 * up)
        assert not tail(1.1 * up)


# --------------------------------------------------------------------------- claims
@pytest.mark.slow
def test_claims_l2_best_agrees_with_simulate(tmp_path, capsys):
    spec = EXAMPLES / "paper_sim.toml"
    assert main(["claims", str(spec), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ids = [c["id"] for c in doc["claims"]]
    for cid in ("reaching", "stability", "eq22", "l2_best", "low_amplitude_u", "smooth_u", "T_tradeoff",
                "k_tradeoff", "filter24_vs_21", "estimator_off_error"):  # fmt: skip
        assert cid in ids
    assert all(set(c) >= {"id", "text", "verdict", "evidence"} for c in doc["claims"])
    assert all(c["verdict"] in ("verified", "refuted", "not_checkable", "conditional", "inconclusive")
               for c in doc["claims"])  # fmt: skip
    by_id = {c["id"]: c for c in doc["claims"]}
    assert by_id["reaching"]["verdict"] == "conditional"  # (d) assumes w_hat = w
    assert main(["simulate", str(spec), "--compare", "all", "--out", str(tmp_path / "sim"), "--json"]) == 0
    sim = json.loads(capsys.readouterr().out)
    from designer.studies.claims import COMPARED

    six = {k: sim["laws"][k]["l2"] for k in COMPARED}
    best = min(six, key=six.get)
    l2 = next(c for c in doc["claims"] if c["id"] == "l2_best")
    assert l2["verdict"] == ("verified" if best == "ntsm_ude" else "refuted")
    assert f"proposed {six['ntsm_ude']:.4g}" in l2["evidence"]


@pytest.mark.slow
def test_claim_stability_refuted_on_a_cycling_design():
    from designer.studies.claims import stability

    spec = parse_spec(paper_sim(rho=2.0, T=0.01, k=0.5).encode())
    by_id = {r.id: r for r in run_checks(build_model(spec))}
    assert stability(spec, by_id)["verdict"] == "refuted"


# --------------------------------------------------------------------------- the loop's knobs
def test_loop_knobs_against_the_python_twin(tmp_path):
    """Input gain, extra delay and the test signals act alike in the C loop and its Python twin."""
    from designer.engine import Loop

    spec = load_spec(EXAMPLES / "paper_sim.toml")
    loop = Loop(spec)
    world = {"input_gain": 0.7, "delay_samples": 3.0, "test_amp": 0.4, "test_omega": 3.0, "test_step": 0.2,
             "test_step_time": 0.05, "ref_scale": 0.5, "dist_scale": 0.5}  # fmt: skip
    c_log = loop.run(3000, cols=None, world=world)
    py = loop.run_python(3000, world=world)
    assert np.max(np.abs(py - c_log)) == 0.0
    col = loop.col
    # the applied u is c times the u computed 3 samples earlier
    assert np.allclose(c_log[3:, col["u_plant"]], 0.7 * c_log[:-3, col["u"]], rtol=0, atol=0)
    t = c_log[:, 0]
    w_spec = 0.5 + 0.5 * np.sin(2 * t) + 0.3 * np.sin(5 * t)  # paper_sim's disturbance
    assert np.allclose(c_log[:, col["w_ext"]], 0.5 * w_spec + 0.4 * np.sin(3.0 * t) + 0.2 * (t > 0.05), rtol=0, atol=1e-14)
    assert np.allclose(c_log[:, col["xd"]], 0.5 * np.sin(t), rtol=0, atol=1e-15)


@pytest.mark.slow
def test_battery_runs_every_law():
    from designer.laws import LAWS
    from designer.util.toml_table import Table

    for law in (k for k, lw in LAWS.items() if lw.defaults):  # every law with compare defaults
        gains = LAWS[law].parse_compare(Table({}, "x"))
        ctl = {"law": law, **LAWS[law].to_table(gains)}  # the law writes its own [controller] table
        spec = spec_of(controller=ctl)
        results = {r.id: r for r in run_checks(build_model(spec))}
        lsim = results["l.sim"]
        assert lsim.status == "measured" and lsim.severity != "error", (law, lsim.message)
        # the switching laws cannot settle below their sampled band: measured, and said so
        # (chatter within the absolute cycle bound holds: it passes)
        loud = [r for r in lsim.data["runs"] if r["kind"] == "chattering" and r["amplitude"] > lsim.data["cycle_bound"]]
        assert (lsim.severity == "warning") == bool(loud), (law, lsim.message)
        assert results["est"].status == "measured"


def test_a_run_that_stopped_early_diverges_whatever_its_logged_e1():
    """A loop stops on a non-finite state or |e1| beyond its abort bound; its log is short and the
    controller's e1 can read small (the sensed position is bounded by the sensor's range).  Given the
    samples asked for, that run diverges; the same log as a whole run converges."""
    ts, n = 1e-4, 100_000
    e1 = 0.08 * np.exp(-5.0 * np.arange(69_000) * ts)  # stopped at 6.9 s, e1 logged as settled
    assert classify(e1, ts, 0.08, 8e-6).kind == "converged"
    stopped = classify(e1, ts, 0.08, 8e-6, samples=n)
    assert stopped.kind == "diverges" and math.isinf(stopped.amplitude)
    assert classify(np.concatenate([e1, e1[-1] * np.ones(n - len(e1))]), ts, 0.08, 8e-6, samples=n).kind == "converged"


@pytest.mark.slow
def test_rig_with_a_small_L_is_refused_by_l_sim():
    """At L = 3.3 the rig's 0.08 m start runs away (the differentiator cannot follow the
    transient's 12 m/s^2): (l.sim) said "converged" from the short log; it is an error now."""
    # without [uncertainty]: the start diverges on the nominal and the rig model already
    text = without_table((EXAMPLES / "pneumatic_rig.toml").read_text().replace("L = 20.0", "L = 3.3"), "uncertainty")
    by_id = {r.id: r for r in run_checks(build_model(parse_spec(text.encode())))}
    assert by_id["l.sim"].severity == "error" and "e(0) = (0.08, 0): diverges" in by_id["l.sim"].message
