"""designer fit: known parameters recovered from logs made by the model itself, an unidentifiable
pair flagged, the command line end to end, the log reader's refusals."""

import importlib.util
import json
import math

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, make_spec, one_worker, to_toml

from designer.cli import main
from designer.engine import Loop
from designer.errors import SpecError
from designer.fit import calibrated_text, fit, log_from_arrays, parse_bounds, parse_columns, read_log
from designer.spec import load_spec, parse_spec
from designer.spec.edit import edited_text

AXIS = EXAMPLES / "calibration" / "small_axis.toml"
AXIS_LOG = EXAMPLES / "calibration" / "small_axis_log.csv"
TRUTH = {"ks": 4.0, "c": 1.6, "b": 2.1}


def _module(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def axis():
    spec = load_spec(AXIS)
    return spec, Loop(spec)


def _log(loop, world, seed, duration=10.0, cols=("t", "u", "x_meas")):
    rows = loop.run(loop.samples(duration), cols=cols, world=world, seed=seed)
    names = {"t": "t", "u": "u", "x_meas": "x", "xd": "xd", "ude_enable": "ude_enable"}
    return log_from_arrays({names[c]: rows[:, j] for j, c in enumerate(cols)}, origin="synthetic")


# --------------------------------------------------------------------------- recovery and coverage
# The coverage itself: benchmarks/fit_coverage.py --quick (30 seeded logs, every parameter's interval
# covering the truth in >= 90 % of them, the rms of (fit - truth)/std error within 0.7..1.3) exits 1
# otherwise, and tests/test_benchmarks.py runs it.


@one_worker("axis")
@pytest.mark.slow
def test_closed_loop_replay(axis):
    """A log without u: the controller and the plant replayed on the logged reference.  Its cost is
    rough at small scales and the loop hides the plant (docs/fit.md), so the check is the fit's
    residual: from 2-3 % off, down to the noise (2.5e-5 m, what the open loop leaves)."""
    spec, loop = axis
    log = _log(loop, TRUTH, seed=77, cols=("t", "x_meas", "xd"))
    near = parse_spec(edited_text(spec.source, {"ks": 4.1, "c": 1.55, "b": 2.15}, "near the truth").encode())
    doc = fit(near, log, fit_initial=True, loop=loop)
    assert doc["replay"]["mode"] == "closed loop"
    assert doc["residual_rms"] < 3.5e-5 < doc["residual_rms_start"], doc["residual_rms"]
    assert "not smooth" in doc["replay"]["how"]
    wrong = log_from_arrays({"t": log.t, "x": log.x, "xd": log.xd * 1.01})
    with pytest.raises(SpecError) as exc:
        fit(spec, wrong, params="ks", loop=loop)
    assert exc.value.key == "column xd"


@pytest.mark.slow
def test_unidentifiable_pair_is_flagged():
    """g = b * b2: the log determines the product only -- both flagged, no value for either, the
    product's interval covers the truth; the others are identified."""
    doc_spec = make_spec(**{
        "name": "pair", "sample_time": 0.002, "plant.f": "-ks*x - c*y", "plant.g": "b*b2",
        "plant.params": {"ks": 5.0, "c": 1.2, "b": 2.6, "b2": 1.0},
        "io": {"reference": "0.08*sin(0.5*t) + 0.03*sin(2.3*t)", "adc_bits": 16},
        "simulation": {"duration": 10.0, "sensor_noise": 0.0005},
    })  # fmt: skip
    spec = parse_spec(to_toml(doc_spec).encode())
    loop = Loop(spec)
    truth = {"ks": 4.0, "c": 1.6, "b": 2.1, "b2": 1.3}
    log = _log(loop, truth, seed=5)
    doc = fit(spec, log, fit_initial=True, loop=loop)
    p = doc["params"]
    for k in ("b", "b2"):
        assert not p[k]["identifiable"] and p[k]["value"] is None and p[k]["interval_95"] is None, p[k]
    for k in ("ks", "c"):
        lo, hi = p[k]["interval_95"]
        assert p[k]["identifiable"] and lo <= truth[k] <= hi, (k, p[k])
    (group,) = doc["identifiability"]["groups"]
    assert sorted(group["params"]) == ["b", "b2"] and group["weights"] == {"b": 1.0, "b2": 1.0}
    lo, hi = group["interval_95"]
    assert lo <= truth["b"] * truth["b2"] <= hi
    # the calibrated spec carries the product in one of them and keeps the other's spec value
    cal = parse_spec(calibrated_text(spec, doc).encode())
    product = cal.plant.params["b"] * cal.plant.params["b2"]
    assert math.isclose(product, group["value"], rel_tol=1e-9)
    assert {cal.plant.params["b"], cal.plant.params["b2"]} & {2.6, 1.0}


# --------------------------------------------------------------------------- the command line
@pytest.mark.slow
def test_cli_fit_tutorial(tmp_path, capsys):
    """The tutorial's command on the shipped log: the calibrated spec keeps the comments and holds
    values whose intervals cover tools/make_calibration_log.py's truth."""
    truth = _module(ROOT / "tools" / "make_calibration_log.py", "make_calibration_log").TRUTH
    out = tmp_path / "cal"
    rc = main(["fit", str(AXIS), "--data", str(AXIS_LOG), "--columns", "t=time_s,u=cmd,x=pos_m", "--fit-initial",
               "--out", str(out), "--json"])  # fmt: skip
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    on_disk = json.loads((out / "fit.json").read_text())
    assert printed["params"] == on_disk["params"]
    for k, v in truth.items():
        e = on_disk["params"][k]
        assert e["identifiable"] and e["interval_95"][0] <= v <= e["interval_95"][1], (k, e)
        assert set(e) >= {"value", "bounds", "std_error", "interval_95", "identifiable"}
    assert set(on_disk) >= {"params", "correlation", "residual_rms"}
    assert on_disk["residual_rms"] < 0.01 * on_disk["residual_rms_start"]
    text = (out / "small_axis.toml").read_text()
    assert "spring rate per unit mass, 1/s^2 (assumed); designer fit: 95 % interval" in text
    cal = load_spec(out / "small_axis.toml")
    assert cal.plant.params["ks"] == on_disk["params"]["ks"]["value"]
    for name in ("fit_overlay.png", "fit_residuals.png", "report.html"):
        assert (out / name).stat().st_size > 1000, name
    assert "Calibration (designer fit)" in (out / "report.html").read_text()


def _csv(path, head, rows):
    path.write_text(",".join(head) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("extra, body, key", [
    (["--columns", "x=pos"], None, "--columns"),
    (["--columns", "q=pos"], None, "--columns"),
    (["--params", "nope"], None, "--params"),
    (["--params", "input_gain"], None, "--params"),
    (["--bounds", "ks=2"], None, "--bounds"),
    (["--bounds", "ks=-1:2"], None, "--bounds"),
    (["--bounds", "c=1:2"], None, "--bounds"),  # c is not fitted with --params ks
    (["--starts", "0"], None, "--starts"),
    ([], "t,u,x\n0,1,0\n0.002,abc,0\n0.004,1,0\n", "column u"),
    ([], "t,u,x\n0,1,0\n0.002,1,0\n0.005,1,0\n", "column t"),
    ([], "t,u,x\n0,1,0\n0.002,1,nan\n0.004,1,0\n", "column x"),
    ([], "t,x\n0,0\n0.002,0\n0.004,0\n", "column u"),
    ([], "t,u,x\n0,1\n", "--data"),
])  # fmt: skip
def test_cli_fit_refusals(tmp_path, capsys, extra, body, key):
    """A bad flag or log: one line naming it, exit 2, nothing written (before any compile)."""
    log = tmp_path / "log.csv"
    log.write_text(body or "t,u,x\n0,1,0\n0.002,1,0\n0.004,1,0\n")
    params = [] if any(a == "--params" for a in extra) else ["--params", "ks"]
    rc = main(["fit", str(AXIS), "--data", str(log), *params, *extra, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and key in err[0], err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow  # pyarrow's import
def test_log_reader(tmp_path):
    """Columns mapped, Parquet read as CSV is, the estimator switch checked."""
    rows = [[k * 0.01, math.sin(k), 0.1 * k, 1 if k < 5 else 0] for k in range(10)]
    csv = _csv(tmp_path / "a.csv", ["time", "cmd", "pos", "ude"], rows)
    log = read_log(csv, parse_columns("t=time,u=cmd,x=pos,ude_enable=ude"))
    assert log.open_loop and log.rows == 10 and math.isclose(log.step, 0.01) and math.isclose(log.ude_off_at(), 0.05)
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    table = pa.table({"time": [r[0] for r in rows], "cmd": [r[1] for r in rows], "pos": [r[2] for r in rows]})
    pq.write_table(table, tmp_path / "a.parquet")
    plog = read_log(tmp_path / "a.parquet", parse_columns("t=time,u=cmd,x=pos"))
    assert np.array_equal(plog.u, log.u) and np.array_equal(plog.x, log.x)
    bad = [[k * 0.01, 0.0, 0.0, 0 if k == 3 else 1] for k in range(6)]  # switched back on
    with pytest.raises(SpecError) as exc:
        read_log(_csv(tmp_path / "b.csv", ["t", "u", "x", "ude_enable"], bad))
    assert exc.value.key == "column ude_enable"
    assert parse_bounds(["m=0.5:inf"]) == {"m": (0.5, math.inf)}


# --------------------------------------------------------------------------- summary targets
@one_worker("axis")
@pytest.mark.slow
def test_summary_targets_recover_known_parameters(axis):
    """[fit.targets] measured on the model at known values: the fit without a log finds them."""
    from designer.fit.targets import measure

    spec, _ = axis
    text = edited_text(spec.source, {"simulation.estimator_off_at": 5.0, "simulation.settle_time": 1.0}, "targets")
    scenario = parse_spec(text.encode())
    loop = Loop(scenario)
    stated = measure(loop, scenario, TRUTH)
    shown = ("estimator_on_rms", "estimator_off_mean_error", "estimator_off_amplitude")
    changes = {f"fit.targets.{k}": {"value": stated[k], "tolerance": 0.01 * abs(stated[k])} for k in shown}
    target_spec = parse_spec(edited_text(scenario.source, {"fit.params": list(TRUTH), **changes}, "t").encode())
    doc = fit(target_spec, None, loop=loop)
    assert doc["log"] is None and set(doc["targets"]) == set(shown)
    for k, v in TRUTH.items():
        e = doc["params"][k]
        assert e["identifiable"] and e["interval_95"][0] <= v <= e["interval_95"][1], (k, e)
    for k in shown:
        t = doc["targets"][k]
        assert abs(t["fitted"] - t["value"]) < t["tolerance"], (k, t)
    cal = parse_spec(doc["_calibrated"].encode())
    assert cal.fit.targets == target_spec.fit.targets  # the calibrated spec keeps the statements it meets


@pytest.mark.parametrize("table, key", [
    ({"targets": {"estimator_on_rms": {"value": 0.0}}}, "fit.targets.estimator_on_rms.tolerance"),
    ({"targets": {"estimator_on_rms": {"value": 0.0, "tolerance": 0.0}}}, "fit.targets.estimator_on_rms.tolerance"),
    ({"targets": {"estimator_off_mean_error": {"value": 0.0, "tolerance": 1.0}}}, "fit.targets.estimator_off_mean_error"),
    ({"targets": {"rms": {"value": 0.0, "tolerance": 1.0}}}, "fit.targets.rms"),
    ({"params": ["nope"]}, "fit.params"),
    ({"params": "c"}, "fit.params"),
    ({"spread": 1}, "fit.spread"),
])  # fmt: skip
def test_fit_table_refusals(table, key):
    doc = make_spec(**{"plant.f": "-c*y", "plant.params": {"c": 1.0}, "simulation": {"duration": 0.5}, "fit": table})
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == key


def test_docs_blocks_match_their_files():
    """Each generated block of docs/fit.md is its script's rendering of its measured file."""
    page = (ROOT / "docs" / "fit.md").read_text()
    scripts = {"fit_coverage": "benchmarks/fit_coverage.py", "fit_rig": "benchmarks/fit_rig.py",
               "rig_sensitivity": "benchmarks/rig_sensitivity.py", "fit_rig_targets": "benchmarks/fit_rig_targets.py",
               "fit_tutorial": "tools/make_calibration_log.py"}  # fmt: skip
    checked = 0
    for name, script in scripts.items():
        measured = ROOT / "docs" / "measured" / f"{name}.json"
        if not measured.is_file():
            continue
        mod = _module(ROOT / script, name)
        block = page[page.index(mod.BEGIN) + len(mod.BEGIN): page.index(mod.END)].strip()
        assert block == mod.render(json.loads(measured.read_text())), name
        checked += 1
    assert checked >= 2  # the coverage and the tutorial are committed with the page
