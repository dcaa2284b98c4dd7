"""The measured verdicts judge the plant, count the faults, grade against thresholds and name their world.

Issue 23 items 1-2 and issue 22 items 1-2.  The references are independent of the battery's
classifier: closed forms (a plant left alone by a controller that computes no u stays where it
is, x_k = x_0 + k Ts y_0), fault counts recomputed from the logged inputs against input_max,
statistics recomputed from the raw log, and the Distribution's own support.
"""

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import EXAMPLES, make_spec, to_toml
from designer.checks.measured import EST_DEFAULT_LIMIT, combine_worlds, estimation_check, loop_check, loop_verdict
from designer.checks.results import W_HAT_EXACT, CheckResult
from designer.cli import main
from designer.engine import PLANT_ERROR
from designer.measured import NOMINAL, Battery, World, declared_worlds
from designer.measured.battery import DEFAULT_CYCLE_AMPLITUDE, cycle_bound
from designer.measured.classify import Run
from designer.measured.worlds import MAX_CORNERS
from designer.spec import parse_spec
from designer.util.bounds import at_least, at_most


def spec_text(**changes) -> str:
    return to_toml(make_spec(**changes))


def spec_of(**changes):
    return parse_spec(spec_text(**changes).encode())


def paper_sim_with(extra: str) -> str:
    """examples/paper_sim.toml with ``extra`` inserted before [actuator] (a table of its own)."""
    text = (EXAMPLES / "paper_sim.toml").read_text()
    return text.replace("[actuator]", extra + "\n\n[actuator]", 1)


def refused(tmp_path, capsys, text) -> str:
    """The one line ``designer check`` prints for an invalid spec (exit 2, asserted)."""
    p = tmp_path / "spec.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("designer: invalid spec: "), err
    return err[0]


# --------------------------------------------------------------------------- 23.1: refused at load
@pytest.mark.parametrize("input_max", ["1e-3", "1e-300"])
def test_an_input_max_that_excludes_the_check_starts_is_refused(tmp_path, capsys, input_max):
    # the default [check] starts have |e1| = 1: the controller would fault on every sample of them
    line = refused(tmp_path, capsys, paper_sim_with(f"[limits]\ninput_max = {input_max}"))
    assert line.startswith("designer: invalid spec: limits.input_max: check.initial_errors") and "(1, 0)" in line


def test_a_stated_start_beyond_input_max_is_named(tmp_path, capsys):
    text = spec_text(**{"limits.input_max": 0.4, "check.initial_errors": [[0.3, 0.0], [0.0, 0.5]]})
    line = refused(tmp_path, capsys, text)
    assert "limits.input_max: check.initial_errors[1]: the initial error (0, 0.5)" in line


def test_x0_beyond_input_max_is_refused(tmp_path, capsys):
    text = (EXAMPLES / "paper_sim.toml").read_text().replace("x0 = 0.5 ", "x0 = 2000.0 ", 1)
    line = refused(tmp_path, capsys, text)  # input_max is its default: the key is x0's own
    assert line.startswith("designer: invalid spec: simulation.x0: ") and "input_max = 1000 (its default)" in line


def test_a_reference_beyond_input_max_is_refused_with_the_derivative_that_leaves_it(tmp_path, capsys):
    # x_d = 0.1 sin(10 t): |x_d| <= 0.1, |x_d'| <= 1, |x_d''| <= 10 in closed form
    base = {"simulation.duration": 2.0, "simulation.reference": "0.1*sin(10*t)", "check.initial_errors": [[0.05, 0.0]]}
    line = refused(tmp_path, capsys, spec_text(**base, **{"limits.input_max": 5.0}))
    assert "limits.input_max: simulation.reference: x_d'' reaching 10" in line
    parse_spec(spec_text(**base, **{"limits.input_max": 10.5}).encode())  # within it: accepted


# --------------------------------------------------------------------------- 23.1: the plant is judged
def faulting_spec(**more):
    """A loop whose start lies within input_max = 0.6 but whose velocity leaves it on the way to
    the surface (|e2| reaches 0.5^(3/5) = 0.66 on sigma = 0): the controller faults mid-run."""
    return spec_of(**{"limits.input_max": 0.6, "check.initial_errors": [[0.5, 0.0]], "check.duration": 3.0, **more})


@pytest.mark.slow
def test_a_controller_that_faults_mid_run_is_not_converged():
    spec = faulting_spec()
    b = Battery(spec)
    (run,) = b.initial_error_runs()
    # the faults counted from the logged inputs (x_meas, y, x_d and its derivatives) against input_max
    n = b.samples(spec.check.duration, "test")
    log = b.loop.run(n, cols=("x_meas", "y", "xd", "xd_dot", "xd_ddot"), world=b.initial_error_world((0.5, 0.0)))
    beyond = int(np.count_nonzero(np.max(np.abs(log), axis=1) > spec.limits.input_max))
    assert beyond > 0 and run.kind == "faults" and run.faults == beyond
    res = loop_check(loop_verdict(b, {"initial_errors": [run]}))
    assert res.severity == "error" and "FAULTS" in res.message and "converged" not in res.message


@pytest.mark.slow
def test_every_sample_faulting_leaves_the_plant_where_it_is():
    # input_max retuned at run time far below every input: no u is ever computed, u stays 0, and
    # the plant (x' = y, y' = 0) drifts as x_k = x_0 + k Ts y_0
    spec = spec_of(**{"check.duration": 2.0, "check.initial_errors": [[1.0, 0.0], [0.0, 0.5]]})
    b = Battery(spec)
    n = b.samples(spec.check.duration, "test")
    for (e1, e2), run in zip(spec.check.initial_errors, b.initial_error_runs(params={"input_max": 1e-300})):
        assert run.kind == "faults" and run.faults == n == run.samples
        assert run.amplitude == pytest.approx(abs(e1 + e2 * (n - 1) * spec.sample_time), rel=1e-9)
        assert "converged" not in run.describe()


@pytest.mark.slow
def test_simulate_metrics_and_run_statistics_judge_the_plant(tmp_path):
    from designer.sim import simulate

    spec = faulting_spec(**{"simulation.duration": 2.0, "simulation.x0": 0.5, "simulation.reference": "0",
                            "simulation.settling_band": 0.01})  # fmt: skip
    logs = {}
    doc = simulate(spec, out_dir=tmp_path, python_check=False, reference=False, progress=False, figures_on=False,
                   checks=False, logs=logs)  # fmt: skip
    (key, m), = doc["laws"].items()
    cols, log = logs[key]
    col = {c: i for i, c in enumerate(cols)}
    e = log[:, col["x"]] - log[:, col["xd"]]
    faults = int(np.count_nonzero(log[:, col["fault"]]))
    assert faults > 0 and m["fault_samples"] == faults
    assert m["settling_time"] is None  # faulted: never settled, whatever the band says
    assert m["l2"] == pytest.approx(math.sqrt(float(np.mean(e * e))), rel=1e-12)
    # the loop's C statistics (the sweep's engine) agree with the log, on the plant's x - x_d
    from designer.engine import Loop

    stats = Loop(spec).run_stats(len(log), m["settling_band"])
    assert stats["fault_samples"] == faults and stats["settling_time"] is None
    assert stats["l2"] == pytest.approx(m["l2"], rel=1e-9)
    assert stats["max_abs_e1"] == pytest.approx(float(np.max(np.abs(e))), rel=1e-12)


def test_the_derived_plant_error_column_is_x_minus_xd():
    b = Battery(spec_of(**{"check.duration": 1.0}))
    world = b.initial_error_world((0.2, 0.1))
    log = b.loop.run(5000, cols=(PLANT_ERROR, "x", "xd", "e1"), world=world)
    assert np.array_equal(log[:, 0], log[:, 1] - log[:, 2])


# --------------------------------------------------------------------------- 23.2: grades
@pytest.mark.slow
def test_conditional_proofs_keep_proven_and_say_if_w_hat_equals_w():
    from designer.checks.ntsm_ude import ntsm_ude_checks
    from designer.model import build_model
    from designer.studies.claims import reaching

    res = {r.id: r for r in ntsm_ude_checks(build_model(spec_of()))}
    for cid in ("d", "e"):
        r = res[cid]
        assert r.status == "proven" and r.assumes == (W_HAT_EXACT,) and "if ŵ = w" in r.message
        assert r.as_dict()["assumes"] == [W_HAT_EXACT]
        assert CheckResult.from_dict(json.loads(json.dumps(r.as_dict()))).assumes == (W_HAT_EXACT,)
    assert res["b"].assumes == () and res["b"].as_dict()["assumes"] == []
    claim = reaching(spec_of(), res)
    assert claim["verdict"] == "conditional" and W_HAT_EXACT in claim["evidence"]


def _est_battery(limit=None, has_estimate=True):
    """The fields of a battery that (est)'s grading reads."""
    req = SimpleNamespace(max_estimation_error_ratio=limit)
    return SimpleNamespace(spec=SimpleNamespace(requirements=req), has_estimate=has_estimate,
                           world=SimpleNamespace(description="a test world"))  # fmt: skip


def _est_measured(gain, scenario=None, faults=0):
    sin = {"omega": 2.0, "amplitude": 0.5, "finite": True, "e1_gain": 1e-3, "measured_gain": gain,
           "fault_samples": faults}  # fmt: skip
    step = {"amplitude": 0.5, "max_abs_e1": 1e-3, "fault_samples": 0, "finite": True}
    sc = None if scenario is None else {"finite": True, "max_abs_e1": 1e-3, "estimation_error_scenario": scenario,
                                        "fault_samples": 0}  # fmt: skip
    return {"sinusoids": [sin], "step": step, "scenario": sc}


@pytest.mark.parametrize("gain, scenario, limit, severity", [
    (0.5, 0.9, None, "pass"),                  # below the default 1 everywhere
    (EST_DEFAULT_LIMIT, 0.2, None, "error"),   # no better than w_hat = 0 at 2 rad/s
    (0.2, 27.26, None, "error"),               # the 2726 % in the scenario
    (0.2, 0.3, 0.25, "error"),                 # within 1, above the stated bound
    (0.2, 0.25, 0.25, "pass"),                 # a stated bound is inclusive
])  # fmt: skip
def test_est_passes_only_below_its_threshold(gain, scenario, limit, severity):
    res = estimation_check(_est_battery(limit), _est_measured(gain, scenario))
    assert res.severity == severity
    assert res.data["worst_relative_error"] == max(gain, scenario)


def test_est_fails_on_a_fault_and_grades_a_law_without_estimate_on_boundedness():
    assert estimation_check(_est_battery(), _est_measured(0.1, faults=3)).severity == "error"
    res = estimation_check(_est_battery(has_estimate=False), _est_measured(float("nan")))
    assert res.severity == "pass" and "no estimate" in res.message


@pytest.mark.slow
def test_the_margin_check_is_an_error_at_a_failing_default_point_unless_relaxed():
    from designer.checks.frequency import stability_margins
    from designer.measured.robustness import margin_points, measured_robustness
    from designer.model import build_model

    # rho = 50, T = 0.01, k = 2 settles on the nominal plant but cycles at half the input gain
    # (about 6 mm at 1.7 Hz, far above the default cycle bound 1e-4)
    changes = {"controller.rho": 50.0, "controller.filter.T": 0.01, "check.duration": 10.0}
    spec = spec_of(**changes)
    b = Battery(spec)
    points = measured_robustness(b, *margin_points(b, spec.requirements))
    assert points["gain x0.5"] is False
    cycles = b.initial_error_runs(world={"input_gain": 0.5})
    assert all(r.kind == "limit cycle" and r.amplitude > 10 * b.cycle_accept for r in cycles)
    res = stability_margins(build_model(spec), None, b, points)
    assert res.severity == "error" and res.status == "violated"
    relaxed = spec_of(**changes, **{"requirements.min_gain_margin_db": 0.0, "requirements.min_delay_margin_s": 0.0})
    assert margin_points(b, relaxed.requirements) == ((), 0)
    assert stability_margins(build_model(relaxed), None, b, {}).severity == "pass"


_BOUND = re.compile(r"\|e1\| (<=|<) (\S+?)[,;)]?(?:\s|$)")


@settings(max_examples=300, deadline=None)
@given(kind=st.sampled_from(["converged", "decaying", "diverges", "growing", "stalled", "chattering", "limit cycle",
                             "faults"]),
       amplitude=st.one_of(st.just(0.0), st.floats(min_value=0.0, max_value=1e300, allow_nan=False)),
       tolerance=st.floats(min_value=0.0, max_value=1e3), faults=st.integers(0, 10**6))  # fmt: skip
def test_no_run_text_states_a_bound_the_run_breaks(kind, amplitude, tolerance, faults):
    run = Run(kind, amplitude, 1.0, 3.0, tolerance, 30.0, "e(0) = (1, 0)", faults=faults, samples=10**6)
    text = run.describe()
    for op, number in _BOUND.findall(text):
        assert op == "<=", text  # a strict bound at the value itself would be false
        assert float(number) >= amplitude, text
    assert "< 0" not in text.replace("<= 0", "")


@settings(max_examples=500, deadline=None)
@given(v=st.floats(allow_nan=False, allow_infinity=False), digits=st.integers(1, 6))
def test_bounds_are_rounded_outward(v, digits):
    assert float(at_most(v, digits)) >= v and float(at_least(v, digits)) <= v


# --------------------------------------------------------------------------- 22.1: worlds
@pytest.mark.slow
def test_the_paper_example_declares_the_corners_of_its_uncertainty():
    from designer.spec import load_spec

    spec = load_spec(EXAMPLES / "paper_sim.toml")
    worlds = declared_worlds(spec)
    assert worlds[0] == NOMINAL and all(w.base == "nominal" for w in worlds)  # no [simulation.plant] of its own
    # input_gain +-30 %, disturbance_scale +-50 %, delay_samples 0..2: 2^3 corners of the box
    expect = {(g, d, s) for g in (0.7, 1.3) for d in (0.5, 1.5) for s in (0.0, 2.0)}
    got = {(round(w.values["input_gain"], 12), round(w.values["dist_scale"], 12), w.values["delay_samples"])
           for w in worlds[1:]}  # fmt: skip
    assert got == expect and len(worlds) == 1 + 8
    from designer.measured.robustness import battery_on

    b = battery_on(spec, "uncertainty 3")
    assert b.world == worlds[3] and b.world_values == worlds[3].values
    with pytest.raises(KeyError, match="simulation"):  # paper_sim's [simulation] plant is the nominal one
        battery_on(spec, "simulation")


def test_the_rig_declares_its_own_model_and_latin_hypercube_draws():
    from designer.spec import load_spec

    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    worlds = declared_worlds(spec)
    assert [w.name for w in worlds[:2]] == ["nominal", "simulation"]
    draws = worlds[2:]
    entries = spec.uncertainty.entries
    assert 2 ** len(entries) > MAX_CORNERS and len(draws) == MAX_CORNERS
    for e in entries:  # each entry's strata (of equal probability) are each drawn once
        lo, hi = e.law.support(e.nominal)
        strata = sorted(int((w.values[e.world] - lo) / (hi - lo) * MAX_CORNERS) for w in draws)
        assert strata == list(range(MAX_CORNERS)), e.name
    assert all(w.base == "simulation" for w in draws)


def test_a_spec_with_only_the_nominal_world_runs_no_other():
    from designer.measured.robustness import world_batteries

    spec = spec_of()
    assert declared_worlds(spec) == [NOMINAL]
    assert world_batteries(Battery(spec)) == []


def test_a_combined_check_holds_only_in_every_world_and_names_the_worst():
    ok = CheckResult("l.sim", "closed loop, measured", "pass", "fine", {"runs": [1]}, status="measured")
    bad = CheckResult("l.sim", "closed loop, measured", "error", "DIVERGES there", {"runs": [2]}, status="violated")
    warn = CheckResult("l.sim", "closed loop, measured", "warning", "chatters", {"runs": [3]}, status="measured")
    w1, w2 = World("uncertainty 1", values={"input_gain": 0.7}), World("uncertainty 2", values={"input_gain": 1.3})
    res = combine_worlds([(NOMINAL, ok), (w1, warn), (w2, bad)])
    assert res.severity == "error" and res.status == "violated" and res.data["worst_world"] == "uncertainty 2"
    assert "'uncertainty 2'" in res.message and res.data["runs"] == [1]  # the nominal world's data stay on top
    assert [w["severity"] for w in res.data["worlds"]] == ["pass", "warning", "error"]
    everywhere = combine_worlds([(NOMINAL, ok), (w1, ok)])
    assert everywhere.severity == "pass" and everywhere.data["worst_world"] == "nominal"


# --------------------------------------------------------------------------- 22.2: cycles in absolute terms
def test_the_cycle_bound_is_absolute_and_says_where_it_comes_from():
    assert cycle_bound(spec_of(**{"requirements.max_limit_cycle_amplitude": 3e-3})) == (
        3e-3, "[requirements] max_limit_cycle_amplitude = 0.003")
    band = spec_of(**{"simulation.duration": 1.0, "simulation.settling_band": 0.02})
    v, why = cycle_bound(band)
    assert v == pytest.approx(2e-3) and "a tenth of [simulation] settling_band = 0.02" in why
    v, why = cycle_bound(spec_of())
    assert v == DEFAULT_CYCLE_AMPLITUDE == 1e-4 and "no [simulation] settling_band" in why


@pytest.mark.slow
def test_the_old_rig_design_fails_on_its_own_model():
    """Issue 22: the rig's design as shipped before it was tuned (rho = 150, T = 0.01, k = 0.5,
    beta = 1, the 2 mm band and cycles up to 0.2 mm) holds on the nominal double integrator but
    not on its own model (the pneumatic plant, its solver and sensing path): (l.sim) on the
    `simulation` world fails, and the scenario there leaves the 2 mm band -- the band recomputed
    here from a plain run of the spec's own loop, the same world without the battery."""
    import tomllib

    from designer.engine import Loop
    from designer.measured.robustness import world_batteries

    doc = tomllib.loads((EXAMPLES / "pneumatic_rig.toml").read_text())
    doc["controller"].pop("beta", None)
    doc["controller"].update(p=19, q=17, rho=150.0)
    doc["controller"]["filter"].update(order=2, T=0.01, k=0.5)
    doc["requirements"] = {"max_limit_cycle_amplitude": 2.0e-4}
    doc["simulation"]["settling_band"] = 0.002
    spec = parse_spec(to_toml(doc).encode())
    nominal = Battery(spec)
    rig = next(b for b in world_batteries(nominal) if b.world.name == "simulation")
    verdict = loop_verdict(rig, {"initial_errors": rig.initial_error_runs()})
    res = loop_check(verdict)
    assert res.severity == "error" and verdict.largest_sustained > spec.requirements.max_limit_cycle_amplitude
    sc = rig.scenario()
    sim = spec.simulation
    n = round(sim.duration / spec.sample_time)
    log = Loop(spec).run(n, cols=("x", "xd"), world={"x0": sim.x0, "y0": sim.y0, "noise": 0.0})
    half = log[len(log) // 2 :]
    assert sc["max_abs_e1"] == pytest.approx(float(np.max(np.abs(half[:, 0] - half[:, 1]))), rel=1e-12)
    assert sc["max_abs_e1"] > sim.settling_band


@pytest.mark.slow
def test_the_measured_margins_do_not_move_with_the_check_starts():
    """Issue 22 item 2: the margins are where the steady cycle crosses an absolute bound (here a
    tenth of the 0.01 settling band), so examples/paper_sim.toml's [check] starts scaled by 10 leave
    the delay margin in place -- it sat where a ~31 Hz cycle of 1e-6 crossed 1e-4 |e(0)| of the
    smallest start, and moved by 68 % -- and the upper gain margin null on both.  The lower gain
    margin moves by about 10 %: there the loop has a second, large cycle (mm, far above the bound)
    beside the settling equilibrium, and which one a start reaches depends on the start -- a
    property of the loop's region of attraction, not of a tolerance, which the test checks."""
    from designer.measured import nominal_margins

    text = (EXAMPLES / "paper_sim.toml").read_text()
    defaults = [[1.0, 0.0], [-0.1, 0.0], [0.0, 0.5], [0.01, -0.01]]
    found = []
    for scale in (1.0, 10.0):
        errs = [[scale * a, scale * b] for a, b in defaults]
        stated = text.replace("[actuator]", f"[check]\ninitial_errors = {errs!r}\n\n[actuator]")
        b = Battery(parse_spec(stated.encode()))
        found.append((b, nominal_margins(b).all()))
    (b1, m1), (_, m10) = found
    d1, d10 = m1["delay_margin_measured_s"], m10["delay_margin_measured_s"]
    assert d1 > 0 and abs(d10 / d1 - 1.0) < 0.10
    assert m1["gain_margin_measured_upper"] is None and m10["gain_margin_measured_upper"] is None
    # at the first failing factor of the [check] starts both attractors are there: some starts
    # settle, the others are caught by the large cycle
    runs = b1.initial_error_runs(world={"input_gain": m1["bracket_lower"][1]})
    assert any(r.kind in ("converged", "decaying") for r in runs)
    assert any(r.kind == "limit cycle" and r.amplitude > b1.cycle_accept for r in runs)


@pytest.mark.slow
def test_analyze_reports_the_cycle_curves_and_the_region_of_attraction():
    from designer.measured import nominal_margins, region_of_attraction

    spec = spec_of(**{"check.initial_errors": [[0.1, 0.0], [0.0, 0.05]], "check.duration": 5.0,
                      "actuator": {"u_min": -100.0, "u_max": 100.0}})  # fmt: skip
    b = Battery(spec)
    search = nominal_margins(b)
    curves = search.curves()
    margins = search.all()
    gain = dict((c, a) for c, a in curves["cycle_amplitude_vs_gain"])
    assert gain and all(a is None or a >= 0 for a in gain.values())
    assert curves["cycle_amplitude_bound"] == b.cycle_accept
    # the curve is the same runs as the search: every factor between the last holding one and 1
    # is bounded; the walk down goes on past the first failing factor (two that do not hold)
    if margins["bracket_lower"] is not None:
        last_ok, first_bad = margins["bracket_lower"]
        assert all(a is not None for c, a in gain.items() if last_ok <= c <= 1.0)
        assert min(gain) < first_bad
    assert [d for d, _ in curves["cycle_amplitude_vs_delay"]][:3] == [0.0, spec.sample_time, 2 * spec.sample_time]
    roa = region_of_attraction(b)
    assert roa["box_extent"] == [0.1, 0.05]
    assert roa["scale"] is not None and roa["e1_max"] == pytest.approx(0.1 * roa["scale"])
    # every box tried up to the largest holds; the scan stops at the first that does not
    assert all(t["holds"] == (t["scale"] <= roa["scale"]) for t in roa["tried"])
    if roa["first_failing_scale"] is not None:
        assert roa["tried"][-1]["scale"] == roa["first_failing_scale"] and roa["tried"][-1]["failing"]


@pytest.mark.slow
def test_filter24_vs_21_within_its_resolution_is_inconclusive():
    """Issue 23: on examples/paper_sim.toml the two filters' u_n peaks differ by about 0.1 %
    (10.96 against 10.97), less than the peak moves over the root-finder's tolerance on the
    retuned T: neither verified nor refuted, and the evidence states the resolution."""
    from designer.spec import load_spec
    from designer.studies.claims import filter24_vs_21

    spec = load_spec(EXAMPLES / "paper_sim.toml")
    claim = filter24_vs_21(spec, Battery(spec))
    numbers = re.search(r"u_n peak (\S+?);.*u_n peak (\S+?) .*difference (\S+) against the resolution (\S+) ",
                        claim["evidence"])  # fmt: skip
    p24, p21, diff, resolution = (float(v) for v in numbers.groups())
    # the peaks are printed to 4 digits: each within half a unit of its last digit
    assert abs(diff - abs(p24 - p21)) <= 1e-3 * max(p24, p21)
    assert claim["verdict"] == "inconclusive" and diff <= resolution, claim["evidence"]
    assert abs(p24 - p21) < 0.01 * p21  # the 0.1 % the issue found
