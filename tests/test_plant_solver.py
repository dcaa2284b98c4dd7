"""[simulation] plant_solver / plant_substeps: the true plant integrated between samples, u held.

The generated C loop against independently derived trajectories: scipy's solve_ivp on the same
ODE with the same zero-order-held inputs (RK4, whose error falls as (Ts/N)^4), a forward-Euler
loop written here (Euler, to rounding), and the rig example's convergence when the plant step
is halved.  Spec validation of the two keys and of the run's cost bound.
"""

import math

import numpy as np
import pytest
from conftest import EXAMPLES, make_spec, need_tool, one_worker, to_toml
from scipy.integrate import solve_ivp

from designer.engine import Loop
from designer.errors import SpecError
from designer.sim.reference import plant_convergence
from designer.spec import load_spec, parse_spec
from designer.spec.load import MAX_PLANT_STEPS

#: compiles, cross-builds or runs whole commands: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

TS = 0.05  # coarse, so that RK4's error stands well above rounding
X0, Y0 = 0.5, -0.2
W = "0.5*sin(3*t) + 1.0"


def _rates(t, s, u):
    x, y = s
    return [y, -4.0 * math.sin(x) - 0.3 * y + 0.7 * u + 0.5 * math.sin(3.0 * t) + 1.0]


def _spec(**sim):
    doc = make_spec(**{"name": "ps", "sample_time": TS, "controller.filter.T": 0.05,
                       "simulation": {"duration": 5.0, "x0": X0, "y0": Y0, "reference": "0", "disturbance": W,
                                      "plant": {"f": "-4*sin(x) - 0.3*y", "g": "0.7"}, **sim}})  # fmt: skip
    return parse_spec(to_toml(doc).encode())


@pytest.fixture(scope="module")
def loop():
    need_tool("gcc")
    return Loop(_spec())


def _exact(n, u):
    """x at t_k = k Ts of the true plant from (X0, Y0), u[k] held over [t_k, t_k+1): solve_ivp
    (DOP853, tolerances near rounding) interval by interval."""
    s, xs = [X0, Y0], []
    for k in range(n):
        xs.append(s[0])
        sol = solve_ivp(_rates, (k * TS, (k + 1) * TS), s, method="DOP853", rtol=1e-13, atol=1e-14, args=(u[k],))
        s = list(sol.y[:, -1])
    return np.array(xs)


def test_spec_defaults():
    sim = _spec().simulation
    assert (sim.plant_solver, sim.plant_substeps) == ("rk4", 1)
    rig = load_spec(EXAMPLES / "pneumatic_rig.toml").simulation
    assert (rig.plant_solver, rig.plant_substeps) == ("rk4", 2)


@one_worker("loop")
def test_rk4_matches_solve_ivp_with_fourth_order_error(loop):
    """The closed loop with the controller's output cut (input_gain = 0: u_plant = 0) is the
    true plant alone under w(t): against solve_ivp, error ~ (Ts/N)^4."""
    n = loop.samples(5.0)
    ref = _exact(n, np.zeros(n))
    errs = []
    for sub in (1, 2, 4):
        log = loop.run(n, cols=("x", "u_plant"), world={"input_gain": 0.0, "plant_substeps": sub})
        assert np.all(log[:, 1] == 0.0)
        errs.append(np.max(np.abs(log[:, 0] - ref)))
    assert errs[0] < 1e-4 and errs[2] < 1e-7, errs
    for a, b in zip(errs, errs[1:]):
        assert 16 / 2.5 < a / b < 16 * 2.5, errs


@one_worker("loop")
def test_plant_run_zoh_inputs_match_solve_ivp(loop):
    """The plant alone with a piecewise-constant input sequence (ZOH), RK4 with 4 substeps."""
    n = 60
    u = np.random.default_rng(7).uniform(-3.0, 3.0, n)
    x = loop.run_plant(u, world={"plant_substeps": 4.0})
    ref = _exact(n, u)
    assert len(x) == n and np.max(np.abs(x - ref)) < 1e-6
    # the input matters: without it the trajectory is another one
    assert np.max(np.abs(loop.run_plant(np.zeros(n), world={"plant_substeps": 4.0}) - ref)) > 1e-2


@one_worker("loop")
@pytest.mark.parametrize("sub", [1, 3])
def test_euler_matches_a_loop_written_here(loop, sub):
    """plant_solver = "euler": N forward-Euler steps of Ts/N per sample, w at the substep times."""
    n = 80
    u = np.random.default_rng(3).uniform(-2.0, 2.0, n)
    x_c = loop.run_plant(u, world={"plant_rk4": 0.0, "plant_substeps": float(sub)})
    x, y, h, xs = X0, Y0, TS / sub, []
    for k in range(n):
        xs.append(x)
        for i in range(sub):
            dx, dy = _rates(k * TS + i * h, (x, y), u[k])
            x, y = x + h * dx, y + h * dy
    assert np.max(np.abs(x_c - np.array(xs))) <= 1e-12
    if sub == 1:  # and the closed loop steps its plant the same way
        spec = _spec(plant_solver="euler")
        lp = Loop(spec)
        log = lp.run(n, cols=("x", "u_plant"))
        assert np.array_equal(lp.run_plant(log[:, 1]), log[:, 0])


@one_worker("loop")
def test_python_twin_matches_c(loop):
    """The Python loop integrates the plant as the C one (RK4, 3 substeps)."""
    n = 60
    c_log = loop.run(n, cols=None, world={"plant_substeps": 3.0})
    py_log = loop.run_python(n, world={"plant_substeps": 3.0})
    assert np.max(np.abs(c_log - py_log)) <= 1e-12 * max(1.0, np.max(np.abs(py_log)))


def test_rig_default_converges_when_the_plant_step_is_halved():
    """The rig example (RK4, its default substeps): replaying the loop's plant input u_plant at
    twice the substeps moves the headline e1 RMS (with the estimator, [10, 30) s) by < 1 %, and
    at the loop's own substeps the replay is the loop's x bit for bit."""
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    lp = Loop(spec)
    log = lp.run(lp.samples(30.0), cols=None)
    assert np.array_equal(lp.run_plant(log[:, lp.col["u_plant"]]), log[:, lp.col["x"]])
    d = plant_convergence(lp, log, math.inf, {"with_estimator": (10.0, 30.0)})
    print({k: v for k, v in d.items() if "change" in k})
    assert d["plant_solver"] == "rk4" and d["plant_substeps"] == 2
    assert d["e1_rms_with_estimator_change_halving_replay"] < 0.01
    assert d["e1_rms_change_halving_replay"] < 0.01
    # Euler at Ts (the paper's solver) is far from converged on the same window: its replay moves x
    # by > 1e-5 m when halved, 1e4 times RK4 x 2's.  (Before issue 16 its headline e1 RMS also
    # moved by > 1 %; the rig model's e1 is now ~7 times larger, which the same |dx| moves by ~0.2 %.)
    e = lp.run(lp.samples(30.0), cols=None, world={"plant_rk4": 0.0, "plant_substeps": 1.0})
    x2 = lp.run_plant(e[:, lp.col["u_plant"]], world={"plant_rk4": 0.0, "plant_substeps": 2.0})
    dx_euler = np.max(np.abs(x2 - e[:, lp.col["x"]]))
    assert dx_euler > 1e-5 and dx_euler > 1e4 * d["max_abs_x_change_halving_replay"]


@pytest.mark.parametrize("key,value,match", [
    ("plant_solver", "radau", "implicit"),
    ("plant_solver", "rk45", "one of"),
    ("plant_solver", 4, "string"),
    ("plant_substeps", 0, ">= 1"),
    ("plant_substeps", 1001, "<= 1000"),
    ("plant_substeps", 2.5, "integer"),
])  # fmt: skip
def test_bad_keys_are_spec_errors(key, value, match):
    with pytest.raises(SpecError, match=match) as e:
        _spec(**{key: value})
    assert e.value.key == f"simulation.{key}"


def test_substeps_count_in_the_run_cost_bound():
    """duration/Ts x plant_substeps is bounded by MAX_PLANT_STEPS."""
    def spec(sub):
        doc = make_spec(name="ps", simulation={"duration": 100.0, "plant_substeps": sub})
        return parse_spec(to_toml(doc).encode())
    samples = 100.0 / 1e-4
    ok = int(MAX_PLANT_STEPS // samples)
    assert spec(ok).simulation.plant_substeps == ok
    with pytest.raises(SpecError, match="plant steps") as e:
        spec(ok + 1)
    assert e.value.key == "simulation.plant_substeps"
