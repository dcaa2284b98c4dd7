"""designer sweep: the [uncertainty] table, the draws, the C statistics against the logged
metrics, and the same numbers in-process, on a local Dask cluster and on a scheduler with two
workers started by hand on 127.0.0.1."""

import json
import math
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import EXAMPLES, make_spec, to_toml
from designer.cli import main
from designer.engine import Loop
from designer.errors import SpecError
from designer.sim import metrics
from designer.spec import load_spec, parse_spec
from designer.spec.uncertainty import TRUNCATE_SD
from designer.sweep import sweep
from designer.sweep.plan import TASK_STEPS, batches, noise_seed, plan_runs
from distributed import Client

SHORT = {"duration": 4.0, "x0": 0.5, "reference": "sin(t)", "disturbance": "0.5 + 0.3*sin(5*t)"}


def pendulum_doc(**uncertainty):
    doc = make_spec(**{
        "name": "swp", "plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
        "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}, "simulation": dict(SHORT),
        "uncertainty": uncertainty or {"m": {"rel": 0.3}, "c": {"min": 0.05, "max": 0.3},
                                       "input_gain": {"normal": 0.1}, "delay_samples": {"min": 0, "max": 3}},
    })  # fmt: skip
    return doc


def pendulum(**uncertainty):
    return parse_spec(to_toml(pendulum_doc(**uncertainty)).encode())


# --------------------------------------------------------------------------- the table
@pytest.mark.parametrize("entry, key", [
    ({"zz": {"rel": 0.1}}, "uncertainty.zz"),
    ({"m": {"rel": 1.0}}, "uncertainty.m.rel"),
    ({"m": {"rel": -0.1}}, "uncertainty.m.rel"),
    ({"m": {"normal": 0.3}}, "uncertainty.m.normal"),
    ({"m": {"normal": 0.0}}, "uncertainty.m.normal"),
    ({"m": 0.3}, "uncertainty.m"),
    ({"m": {"rel": 0.1, "min": 1.0, "max": 2.0}}, "uncertainty.m"),
    ({"m": {"min": 2.0, "max": 1.0}}, "uncertainty.m.max"),
    ({"m": {"min": 1.0}}, "uncertainty.m.max"),
    ({"m": {"rel": 0.1, "spread": 2}}, "uncertainty.m.spread"),
    ({"delay_samples": {"rel": 0.5}}, "uncertainty.delay_samples"),
    ({"delay_samples": {"min": 0, "max": 9000}}, "uncertainty.delay_samples.max"),
    ({"delay_samples": {"min": 0.5, "max": 2}}, "uncertainty.delay_samples.min"),
    ({"sensor_noise": {"rel": 0.5}}, "uncertainty.sensor_noise"),
    ({"sensor_noise": {"min": -1.0, "max": 1.0}}, "uncertainty.sensor_noise"),
    ({"input_gain": {"min": "a", "max": 2}}, "uncertainty.input_gain.min"),
])  # fmt: skip
def test_bad_uncertainty_names_the_key(entry, key):
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(pendulum_doc(**entry)).encode())
    assert exc.value.key == key, exc.value


def test_uncertainty_needs_a_scenario():
    doc = pendulum_doc()
    del doc["simulation"]
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == "uncertainty"


def test_draws_follow_their_laws_and_do_not_depend_on_batching():
    spec = pendulum()
    u = spec.uncertainty
    draws = [u.draw(7, i) for i in range(4000)]
    m = np.array([d["m"] for d in draws])
    assert m.min() >= 0.7 and m.max() <= 1.3 and abs(m.mean() - 1.0) < 0.02  # uniform +-30 % of 1.0
    assert abs(np.std(m) - 0.3 / math.sqrt(3)) < 0.01
    g = np.array([d["input_gain"] for d in draws])
    assert np.all(np.abs(g - 1.0) <= 0.1 * TRUNCATE_SD) and abs(np.std(g) - 0.1) < 0.006
    d = np.array([x["delay_samples"] for x in draws])
    assert set(d) == {0.0, 1.0, 2.0, 3.0}
    c = np.array([x["c"] for x in draws])
    assert c.min() >= 0.05 and c.max() <= 0.3
    assert u.draw(7, 123) == draws[123] and u.draw(8, 123) != draws[123]  # a pure function of (seed, index)
    runs = plan_runs({"a": 3, "b": 1}, 10)
    assert len(runs) == 40 and [r.index for r in runs] == list(range(40))
    for w in (1, 2, 5):
        got = [r for b in batches(runs, w) for r in b]
        assert sorted(r.index for r in got) == list(range(40)) and all(len({r.law for r in b}) == 1 for b in batches(runs, w))
    # a task holds at most TASK_STEPS steps, and the laws' tasks alternate (no law left for the end)
    capped = batches(runs, 1, steps_per_run=TASK_STEPS // 3)
    assert max(len(b) for b in capped) == 3 and sorted(r.index for b in capped for r in b) == list(range(40))
    assert [b[0].law for b in capped[:2]] == ["a", "b"]


# --------------------------------------------------------------------------- the C statistics
@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper_sim", "pendulum", "pneumatic_rig"])
def test_stats_run_matches_the_logged_metrics(example):
    """The C loop's statistics against designer simulate's metrics of the same run's log (numpy)."""
    spec = load_spec(EXAMPLES / f"{example}.toml")
    lp = Loop(spec)
    n = lp.samples(min(spec.simulation.duration, 5.0))
    world = {"input_gain": 1.1, "delay_samples": 1}
    log = lp.run(n, cols=None, world=world)
    band = metrics.settling_band(spec, log[:, lp.col["e1"]], log[:, lp.col["xd"]])
    want = metrics.compute(log, lp.columns, spec.sample_time, band, "w_hat" in lp.col)
    got = lp.run_stats(n, band, world=world)
    for k in ("l2", "energy", "max_abs_u", "tv_u_per_s"):
        assert got[k] == pytest.approx(want[k], rel=1e-12), k
    assert got["settling_time"] == want["settling_time"] and got["finite"] == want["finite"]
    assert got["fault_samples"] == int(np.count_nonzero(log[:, lp.col["fault"]]))
    if "w_hat" in lp.col:
        assert got["max_abs_w_error"] == pytest.approx(want["max_abs_w_error"], rel=1e-15)


@pytest.mark.slow
def test_each_sweep_run_is_the_run_of_its_draw():
    """Every row of an in-process sweep equals a loop run in this test with the draw's world."""
    spec = pendulum()
    doc = sweep(spec, 6, seed=3, workers=1, progress=False)
    lp = Loop(spec)
    n = lp.samples(spec.simulation.duration)
    band = doc["settling_band"]
    for row in doc["rows"]:
        d = spec.uncertainty.draw(3, row["draw"])
        world = {"m": d["m"], "c": d["c"], "input_gain": d["input_gain"], "delay_samples": d["delay_samples"]}
        log = lp.run(n, cols=None, world=world, seed=noise_seed(3, row["draw"]))
        want = metrics.compute(log, lp.columns, spec.sample_time, band, True)
        assert row["l2"] == pytest.approx(want["l2"], rel=1e-12)
        assert row["max_abs_u"] == pytest.approx(want["max_abs_u"], rel=1e-12)
    s = doc["laws"]["ntsm_ude"]
    l2 = sorted(r["l2"] for r in doc["rows"])
    assert s["l2"]["max"] == l2[-1] and s["l2"]["p50"] == pytest.approx(float(np.percentile(l2, 50)))
    assert s["stable_fraction"] == sum(r["stable"] for r in doc["rows"]) / 6


def test_an_unstable_draw_is_counted_and_named():
    """A gain far outside the loop's margin diverges: not stable, and the worst run."""
    spec = pendulum(input_gain={"min": 0.999, "max": 1.001}, delay_samples={"min": 0, "max": 0})
    doc = sweep(spec, 3, seed=1, workers=1, progress=False, grid=["rho=150:150000:2"])
    grid = doc["grid"]
    assert [g["point"]["rho"] for g in grid] == [150.0, 150000.0]
    low, high = (g["laws"]["ntsm_ude"] for g in grid)
    assert low["stable_fraction"] == 1.0 and high["stable_fraction"] == 0.0
    assert doc["laws"]["ntsm_ude"]["worst"]["grid"] == {"rho": 150000.0}


# --------------------------------------------------------------------------- the command
def test_sweep_cli_files_and_json(tmp_path, capsys):
    spec = tmp_path / "swp.toml"
    spec.write_text(to_toml(pendulum_doc()))
    assert main(["sweep", str(spec), "--samples", "4", "--workers", "1", "--grid", "rho=100:200:2",
                 "--out", str(tmp_path / "o"), "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert {"samples", "seed", "laws", "grid", "engine"} <= set(doc)
    law = doc["laws"]["ntsm_ude"]
    assert {"stable_fraction", "l2", "max_abs_u", "tv_u_per_s", "worst"} <= set(law)
    assert set(law["l2"]) >= {"p50", "p95", "max"} and set(law["worst"]) >= {"params", "l2"}
    assert {"backend", "workers", "runs", "steps", "steps_per_s"} <= set(doc["engine"]) and doc["engine"]["runs"] == 8
    out = tmp_path / "o"
    assert (out / "sweep.json").is_file() and (out / "sweep_l2.png").is_file() and (out / "sweep_grid.png").is_file()
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(out / "sweep.parquet").to_pydict()
    assert len(table["index"]) == 8 and set(table) >= {"m", "c", "rho", "l2", "stable"}


@pytest.mark.parametrize("args, key", [
    (["--samples", "3"], "uncertainty"),
    (["--grid", "p=1:3:2"], "--grid"),
    (["--grid", "zz=1:3:2"], "--grid"),
    (["--grid", "rho=1:3"], "--grid"),
    (["--grid", "rho=3:1:4"], "--grid"),
    (["--grid", "rho=1:3:100000"], "--grid"),
    (["--samples", "-1"], "--samples"),
    (["--samples", "1000001"], "uncertainty"),
])  # fmt: skip
def test_sweep_bad_arguments_exit_2(tmp_path, capsys, args, key):
    doc = make_spec(**{"simulation": dict(SHORT)})
    spec = tmp_path / "s.toml"
    spec.write_text(to_toml(doc))
    assert main(["sweep", str(spec), *args, "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f" {key}" in err[0], err
    assert not (tmp_path / "o").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_scheduler_and_two_workers_give_the_in_process_numbers(tmp_path):
    """`dask scheduler` and two `dask worker` processes started here on 127.0.0.1; the sweep sent
    to them gives exactly the numbers of --workers 1, and so does a local cluster of 2."""
    spec = tmp_path / "swp.toml"
    spec.write_text(to_toml(pendulum_doc()))
    base = [sys.executable, "-m", "designer", "sweep", str(spec), "--samples", "8", "--compare", "all", "--json"]
    ref = json.loads(subprocess.run([*base, "--workers", "1", "--out", str(tmp_path / "a")], capture_output=True,
                                    text=True, check=True).stdout)  # fmt: skip
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]  # fmt: skip
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", addr, "--nthreads", "1",
                                           "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
        deadline = time.time() + 60
        while True:  # the sweep waits for one worker; make sure both are in before it starts
            try:
                with Client(addr, timeout=5) as c:
                    if len(c.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            assert time.time() < deadline, "the workers did not join"
            time.sleep(0.5)
        remote = json.loads(subprocess.run([*base, "--scheduler", addr, "--out", str(tmp_path / "b")],
                                           capture_output=True, text=True, check=True).stdout)  # fmt: skip
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    local = json.loads(subprocess.run([*base, "--workers", "2", "--out", str(tmp_path / "c")], capture_output=True,
                                      text=True, check=True).stdout)  # fmt: skip
    assert remote["engine"]["workers"] == 2 and remote["engine"]["backend"].startswith("dask scheduler")
    assert local["engine"]["backend"] == "dask LocalCluster"
    assert len(ref["laws"]) == 7
    assert remote["laws"] == ref["laws"] and local["laws"] == ref["laws"]


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line_exit_1(tmp_path, capsys):
    spec = tmp_path / "swp.toml"
    spec.write_text(to_toml(pendulum_doc()))
    port = _free_port()  # nothing listens there
    assert main(["sweep", str(spec), "--samples", "2", "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--out", str(tmp_path / "o")]) == 1  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the Dask scheduler" in err[0], err
    assert not (tmp_path / "o").exists()
