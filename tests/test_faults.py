"""Run-time faults, state bounds and anti-windup, in C and Python alike."""

import math

import pytest

from conftest import EXAMPLES, make_spec, need_tool, to_toml
from designer.build import build
from designer.util.files import write_files
from designer.laws import LAWS
from designer.spec import load_spec, parse_spec
from designer.verification import load_reference, open_controller

NAN, INF = float("nan"), float("inf")


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    need_tool("gcc")
    tmp = tmp_path_factory.mktemp("faults")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    b = build(spec)
    out = write_files(b.files, tmp / spec.name)
    return load_reference(out), open_controller(out)


def _state(ctl):
    return tuple(getattr(ctl.state, n) for n in ctl.state.__slots__)


@pytest.mark.slow
@pytest.mark.parametrize("field", range(5))
@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_nonfinite_input_holds_u_and_state(both, field, bad):
    ref, cctl = both
    py = ref.Controller()
    cctl.reset()
    row = [0.3, -0.1, 0.0, 0.0, 0.0, 1]
    for _ in range(50):
        good = py.step(*row[:5])
        cgood = cctl.step_row(row)
    before = _state(py)
    faulty = list(row)
    faulty[field] = bad
    o = py.step(*faulty[:5])
    c = dict(zip(cctl.outputs, cctl.step_row(faulty)))
    assert o.fault == c["fault"] == 1
    assert o.u == c["u"] == good.u == cgood[0]  # the last valid u
    assert all(v == 0.0 for k, v in o._asdict().items() if k not in ("u", "fault"))
    assert all(math.isfinite(v) for v in c.values())
    assert _state(py)[:-1] == before[:-1]  # frozen (u_last too: it already held u)
    rec = py.step(*row[:5])
    assert rec.fault == 0 and math.isfinite(rec.u)


@pytest.mark.slow
def test_a_parameter_outside_its_rule_is_refused_and_recovered_from(tmp_path):
    """T = 0 (1/T^2 infinite) was once a numeric fault of the step; the run-time rules now refuse
    it before it reaches the step: retune refuses it and keeps the old parameters (the step runs
    on, fault 0), a reset with it makes every step FAULT_CONFIG with u = 0 -- in the C and the
    Python alike -- and a valid T recovers both."""
    from designer.symbolic.names import FAULT_CONFIG

    need_tool("gcc")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    b = build(spec)
    out = write_files(b.files, tmp_path / "g")
    ref = load_reference(out)
    cctl = open_controller(out)
    py = ref.Controller()
    py.params.T = 0.0
    assert py.retune() != 0  # refused: the state keeps the spec's T
    assert py.step(0.2, 0.0, 0.0, 0.0, 0.0).fault == 0
    py.reset()  # reset takes the refused parameters: every step is a configuration fault
    cctl.params.T = 0.0
    cctl.reset()
    for _ in range(3):
        o = py.step(0.2, 0.0, 0.0, 0.0, 0.0)
        c = dict(zip(cctl.outputs, cctl.step_row((0.2, 0.0, 0.0, 0.0, 0.0, 1))))
        assert o.fault == c["fault"] == FAULT_CONFIG and o.u == c["u"] == 0.0  # nothing valid yet: 0
    assert py.state.zf0 == py.state.zf1 == 0.0
    py.params.T = cctl.params.T = spec.gains["T"]
    py.reset()
    cctl.reset()
    o = py.step(0.2, 0.0, 0.0, 0.0, 0.0)
    c = dict(zip(cctl.outputs, cctl.step_row((0.2, 0.0, 0.0, 0.0, 0.0, 1))))
    assert o.fault == c["fault"] == 0 and o.u == c["u"] != 0.0


def test_state_bound(tmp_path):
    spec = parse_spec(to_toml(make_spec(**{"name": "sb", "limits": {"state_max": 0.5}})).encode())
    ref = load_reference(write_files(build(spec, run_check=False).files, tmp_path / "g"))
    ctl = ref.Controller()
    peak = 0.0
    for _ in range(20000):  # a sigma held at 1 drives the estimator's integral without end
        ctl.step(1.0, 0.0, 0.0, 0.0, 0.0)
        peak = max(peak, abs(ctl.state.zf0), abs(ctl.state.zf1))
    assert peak == 0.5


def _overshoot(law, gains, aw, tmp_path, ude=True, umax=0.5, seconds=15.0):
    """x from rest towards x_d = 1 with |u| <= 0.5: seconds of saturation, then release."""
    doc = make_spec(**{"name": "aw", "controller": {"law": law, **gains},
                       "actuator": {"u_min": -umax, "u_max": umax, "anti_windup": aw}})  # fmt: skip
    spec = parse_spec(to_toml(doc).encode())
    ref = load_reference(write_files(build(spec, run_check=False).files, tmp_path / f"{law}{aw}{ude}"))
    ctl = ref.Controller()
    x = y = 0.0
    ts, peak, saturated = 1e-4, -math.inf, 0
    for _ in range(int(seconds / ts)):
        o = ctl.step(x, y, 1.0, 0.0, 0.0, ude_enable=ude)
        x, y = x + ts * y, y + ts * o.u
        peak = max(peak, x)
        saturated += abs(o.u) >= umax
    return peak - 1.0, saturated * ts


@pytest.mark.slow
def test_anti_windup_paper_estimator(tmp_path):
    g = LAWS["ntsm_ude"].defaults
    with_aw, sat = _overshoot("ntsm_ude", g, True, tmp_path)
    without, _ = _overshoot("ntsm_ude", g, False, tmp_path)
    no_estimator, _ = _overshoot("ntsm_ude", g, True, tmp_path, ude=False)
    assert sat > 1.5  # a long saturation really happened
    assert with_aw < no_estimator + 1e-3  # no windup overshoot: as without any integral action
    assert without > 0.5  # the literal (11) winds up (the test would notice a missing anti-windup)


def test_anti_windup_pid(tmp_path):
    g = LAWS["pid"].defaults
    with_aw, sat = _overshoot("pid", g, True, tmp_path)
    without, _ = _overshoot("pid", g, False, tmp_path)
    pd_only, _ = _overshoot("pid", dict(g, ki=1e-9), True, tmp_path)  # the same loop, no integral
    assert sat > 1.5
    assert with_aw < pd_only + 0.01  # the saturated PD's own overshoot, none added by windup
    assert without > pd_only + 0.5


def test_studies_judge_the_plant_not_the_controllers_e1():
    """The bug class: a faulting step reports e1 = 0, and a figure read from that column calls the
    loop converged.  The switch-off metrics, the default column of a run and the switch-off study
    read the plant's x - x_d; here the controller's e1 column is 0 throughout and x - x_d is not."""
    import numpy as np

    from designer.engine import PLANT_ERROR
    from designer.engine.compiled import CompiledLoop
    from designer.sim import switch_off_metrics
    from designer.studies import switch_off

    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    sim = spec.simulation
    ts = spec.sample_time
    t = np.arange(0.0, sim.duration, 100 * ts)
    xd = 0.08 * np.sin(0.2 * t)
    x = xd + 0.003 * np.cos(3.0 * t)  # the plant's own error: 3 mm, whatever the controller says
    columns = ("t", "e1", "x", "xd")
    log = np.column_stack([t, np.zeros_like(t), x, xd])
    got = switch_off_metrics(spec, columns, log)
    on = (t >= sim.settle_time) & (t < sim.estimator_off_at)
    assert got["e1_rms_with_estimator"] == pytest.approx(float(np.sqrt(np.mean((x - xd)[on] ** 2))), rel=1e-12)
    assert got["e1_rms_with_estimator"] > 1e-3
    assert PLANT_ERROR in switch_off.COLUMNS and "e1" not in switch_off.COLUMNS
    import inspect

    assert inspect.signature(CompiledLoop.run).parameters["cols"].default == ("t", PLANT_ERROR)
