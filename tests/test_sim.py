"""The simulation engine: C loop vs Python loop, metrics against closed forms, the outputs."""

import json
import math

import numpy as np
import pytest

from conftest import EXAMPLES, make_spec, need_tool, one_worker, to_toml
from designer.cli import main
from designer.engine import BASE_COLUMNS, Loop
from designer.laws import VARIANTS
from designer.sim import metrics, simulate, variants
from designer.sim.reference import reference_run
from designer.spec import load_spec, parse_spec

SHORT = {"duration": 1.0, "x0": 0.5, "reference": "sin(t)", "disturbance": "0.5 + 0.5*sin(2*t) + 0.3*sin(5*t)"}


def short_spec(**changes):
    doc = make_spec(**{"name": "s", "simulation": dict(SHORT), "actuator": {"u_min": -100.0, "u_max": 100.0}})
    for k, v in changes.items():
        doc.setdefault("simulation", {})[k] = v
    return parse_spec(to_toml(doc).encode())


@pytest.fixture(scope="module")
def builds():
    need_tool("gcc")
    return [(k, Loop(s)) for k, s in variants(short_spec(), True)]


@one_worker("builds")
@pytest.mark.slow
def test_seven_variants(builds):
    assert [k for k, _ in builds] == [v.key for v in VARIANTS]  # the registry's variants, in its order


@one_worker("builds")
@pytest.mark.slow
def test_c_loop_matches_python_loop(builds):
    """The loop in C and the same loop around the Python reference give the same trajectories."""
    for key, b in builds:
        n = b.samples(b.spec.simulation.duration)
        c_log, _ = b.run(n, cols=None, timed=True)
        py_log = b.run_python(n)
        assert c_log.shape == py_log.shape == (n, len(b.columns))
        assert np.max(np.abs(c_log - py_log)) <= 1e-12 * max(1.0, np.max(np.abs(py_log))), key


def test_estimator_switch_off(tmp_path):
    need_tool("gcc")
    spec = short_spec(estimator_off_at=0.5)
    b = Loop(spec)
    log = b.run(b.samples(spec.simulation.duration), cols=None, ude_off_at=0.5)
    col = {c: i for i, c in enumerate(b.columns)}
    t = log[:, col["t"]]
    assert np.all(log[t < 0.5, col["ude_enable"]] == 1) and np.all(log[t >= 0.5, col["ude_enable"]] == 0)
    assert np.all(log[t >= 0.5, col["u_n"]] == 0.0) and np.any(log[t < 0.5, col["u_n"]] != 0.0)


def test_discretisation_error_is_first_order(tmp_path):
    """Euler's global error against the RK4 reference halves when Ts halves."""
    need_tool("gcc")
    errs = []
    for ts in (2e-4, 1e-4):
        doc = make_spec(**{"name": "d", "sample_time": ts, "simulation": dict(SHORT, plant_solver="euler"),
                           "controller.filter.T": 0.05})  # fmt: skip
        spec = parse_spec(to_toml(doc).encode())
        b = Loop(spec)
        log = b.run(b.samples(spec.simulation.duration), cols=None)
        _, xr, _, _ = reference_run(b, len(log))
        errs.append(np.max(np.abs(log[:, 1] - xr)))
    assert 1.6 < errs[0] / errs[1] < 2.5, errs


def _log(columns, **cols):
    n = len(next(iter(cols.values())))
    out = np.zeros((n, len(columns)))
    for name, v in cols.items():
        out[:, columns.index(name)] = v
    return out


COLS = list(BASE_COLUMNS) + ["u", "sigma", "w_hat", "e1", "e2", "fault"]


def test_metrics_closed_forms():
    ts, tf = 1e-3, 10.0
    t = np.arange(int(tf / ts)) * ts
    e1 = 0.3 * np.sin(2 * math.pi * t)  # ten full periods: RMS = 0.3/sqrt(2)
    u = np.where((t // 0.5) % 2 == 0, 1.0, -1.0)  # square wave, 19 switches of 2
    w = np.full_like(t, 0.5)
    # the metrics judge the plant's x - x_d (x_d = 0 here), not the controller's output e1
    m = metrics.compute(_log(COLS, t=t, x=e1, u=u, w=w, w_hat=w - 0.1), COLS, ts, 0.01, True)
    assert m["l2"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-9)
    assert m["energy"] == pytest.approx(tf, rel=1e-12)
    assert m["max_abs_u"] == 1.0
    assert m["tv_u_per_s"] == pytest.approx(19 * 2 / tf, rel=1e-12)
    assert m["max_abs_w_error"] == pytest.approx(0.1)
    assert m["settling_time"] is None  # a sinusoid of 0.3 never stays in a band of 0.01


def test_settling_time_closed_form():
    ts = 1e-4
    t = np.arange(100000) * ts
    e1 = np.exp(-t)
    m = metrics.compute(_log(COLS, t=t, x=e1), COLS, ts, 0.01, False)
    assert m["settling_time"] == pytest.approx(math.log(100), abs=ts)
    # one faulted sample: the controller stopped acting there, the run has not settled
    fault = np.zeros_like(t)
    fault[500] = 1.0
    m = metrics.compute(_log(COLS, t=t, x=e1, fault=fault), COLS, ts, 0.01, False)
    assert m["fault_samples"] == 1 and m["settling_time"] is None


@pytest.mark.slow
def test_simulate_outputs(tmp_path):
    need_tool("gcc")
    doc = simulate(short_spec(), compare_all=True, out_dir=tmp_path, progress=False)
    assert len(doc["laws"]) == 7
    for key, m in doc["laws"].items():
        assert {"l2", "energy", "max_abs_u", "tv_u_per_s", "settling_time"} <= set(m), key
        assert m["finite"] and m["discretisation"]["max_abs_x_error"] < 1e-2
    assert "max_abs_w_error" in doc["laws"]["ntsm_ude"] and "max_abs_w_error" not in doc["laws"]["pid"]
    assert doc["engine"]["python_cross_check"]["max_abs_difference"] == 0.0
    assert sorted(p.name for p in tmp_path.glob("fig*.png")) == sorted(doc["figures"]) and len(doc["figures"]) == 12  # Figs. 1-10 and the per-law panels
    assert json.loads((tmp_path / "metrics.json").read_text())["laws"].keys() == doc["laws"].keys()
    # each comparison law's manifest describes that law: its spec text reads back to its gains
    import hashlib

    from designer.sim import variants

    for key, vspec in variants(short_spec(), True)[1:]:
        man = json.loads((tmp_path / "code" / key / "manifest.json").read_text())
        assert man["spec_sha256"] == hashlib.sha256(man["spec_source"].encode()).hexdigest()
        back = parse_spec(man["spec_source"].replace(man["name"], "v", 1).encode())
        assert (back.law, back.gains) == (vspec.law, vspec.gains) and man["law"] == vspec.law
    # chattering: the switching laws' control varies orders of magnitude more than the continuous ones
    assert doc["laws"]["fosm"]["tv_u_per_s"] > 100 * doc["laws"]["ntsm_ude"]["tv_u_per_s"]


@pytest.mark.slow
def test_simulate_cli(tmp_path, write_spec, capsys):
    need_tool("gcc")
    doc = make_spec(**{"name": "c", "simulation": dict(SHORT)})
    path = write_spec(doc)
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["laws"]) == ["ntsm_ude"]
    assert main(["simulate", str(path), "--compare", "all", "--out", str(tmp_path / "o2"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {v.key for v in VARIANTS} <= set(out["laws"])


def test_simulate_without_section(tmp_path, write_spec, capsys):
    assert main(["simulate", str(write_spec(make_spec())), "--out", str(tmp_path / "o")]) == 1
    assert "[simulation]" in capsys.readouterr().err


@pytest.mark.parametrize(
    "changes, key",
    [
        ({"simulation.duration": None}, "simulation.duration"),
        ({"simulation.duration": -1.0}, "simulation.duration"),
        ({"simulation.reference": "abs(t)"}, "simulation.reference"),
        ({"simulation.reference": "x"}, "simulation.reference"),
        ({"simulation.disturbance": "q*t"}, "simulation.disturbance"),
        ({"simulation.estimator_off_at": -1.0}, "simulation.estimator_off_at"),
        ({"simulation.compare": {"lqr": {}}}, "simulation.compare.lqr"),
        ({"simulation.compare": {"ntsmc": {"beta": 2.5}}}, "simulation.compare.ntsmc.beta"),
        ({"simulation.compare": {"pid": {"kq": 1.0}}}, "simulation.compare.pid.kq"),
        ({"simulation.plant": {"g": "zz*x"}}, "simulation.plant.g"),  # zz is no parameter of either plant
        ({"simulation.plant": {"f": "0", "g": "1", "params": {"t": 1.0}}}, "simulation.plant.params.t"),
        ({"simulation.speed": 1}, "simulation.speed"),
        ({"plant.params": {"h": 1.0}}, "plant.params.h"),  # clashes with the FTSMC gain h of --compare all
    ],
)
def test_bad_simulation_section(changes, key):
    from designer.errors import SpecError

    doc = make_spec(**{"simulation": dict(SHORT), **changes})
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == key, exc.value


def test_true_plant_states_only_what_differs():
    """[simulation.plant] overrides the nominal plant: f, g and the other parameters are the
    nominal ones unless given (the README's example, which gives only l)."""
    doc = make_spec(**{"plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
                       "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0},
                       "simulation": dict(SHORT, plant={"params": {"l": 1.1}})})  # fmt: skip
    spec = parse_spec(to_toml(doc).encode())
    true = spec.simulation.plant
    assert true.params == {"g0": 9.81, "l": 1.1, "c": 0.1, "m": 1.0}
    assert (true.f_text, true.g_text) == (spec.plant.f_text, spec.plant.g_text)
    assert spec.plant.params["l"] == 0.5  # the controller's model is untouched
    doc["simulation"]["plant"] = {"g": "2/(m*l**2)", "params": {"extra": 3.0}}
    true = parse_spec(to_toml(doc).encode()).simulation.plant
    assert true.g_text == "2/(m*l**2)" and true.params["extra"] == 3.0 and true.params["l"] == 0.5


def test_examples_have_scenarios():
    for ex in ("paper_sim", "pendulum"):
        spec = load_spec(EXAMPLES / f"{ex}.toml")
        assert spec.simulation is not None
    pend = load_spec(EXAMPLES / "pendulum.toml")
    assert pend.simulation.plant.params != pend.plant.params  # the deliberate mismatch
    from designer.symbolic.proof import abs_bound

    paper = load_spec(EXAMPLES / "paper_sim.toml")
    assert float(abs_bound(paper.simulation.disturbance, paper.simulation.t)) < 2.0  # |w| < 2 = rho of FOSM, NTSMC
