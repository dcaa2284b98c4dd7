"""``designer sweep`` refuses a bad argument or grid point at once -- exit 2, one line naming the
flag -- before anything is compiled or any cluster is started."""

from __future__ import annotations

import tomllib

import pytest

import designer.sweep as sweep_module
from designer.cli import main
from designer.engine import Loop
from designer.errors import SpecError
from designer.spec import load_spec, parse_spec
from designer.util.toml_write import dumps as toml_dumps
from designer.sweep.plan import MAX_SAMPLES, MAX_SEED, MAX_WORKERS, check_grid, check_scheduler, parse_grid, spec_key

from conftest import EXAMPLES, make_spec, run_cli, to_toml

SIM = {"duration": 0.5}
ACTUATOR = {"u_min": -100.0, "u_max": 100.0}


@pytest.fixture
def nothing_starts(monkeypatch):
    """Compiling a loop or starting the runs fails the test: a refusal must come first."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the sweep compiled or started something before refusing its arguments")

    monkeypatch.setattr(Loop, "compile", forbidden)
    monkeypatch.setattr(sweep_module, "execute", forbidden)


def _spec(tmp_path, uncertainty=True) -> str:
    doc = make_spec(simulation=dict(SIM), actuator=dict(ACTUATOR))
    text = to_toml(doc) + ("\n[uncertainty]\ninput_gain = { rel = 0.2 }\n" if uncertainty else "")
    path = tmp_path / "s.toml"
    path.write_text(text)
    return str(path)


def _refused(capsys, tmp_path, args, flag):
    assert main(["sweep", _spec(tmp_path), *args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"designer: invalid spec: {flag}: "), err
    assert not (tmp_path / "o").exists()
    return err[0]


@pytest.mark.parametrize("args, flag", [
    (["--samples", "2", "--seed", "-1"], "--seed"),
    (["--samples", "2", "--seed", str(MAX_SEED + 1)], "--seed"),
    (["--samples", str(MAX_SAMPLES + 1)], "--samples"),
    (["--samples", "-3"], "--samples"),
    (["--samples", "2", "--workers", str(MAX_WORKERS + 1)], "--workers"),
    (["--samples", "2", "--workers", "0"], "--workers"),
    (["--samples", "2", "--workers", "-4"], "--workers"),
    (["--samples", "2", "--scheduler", "garbage"], "--scheduler"),
    (["--samples", "2", "--scheduler", "tcp://127.0.0.1"], "--scheduler"),  # no port
    (["--samples", "2", "--scheduler", "127.0.0.1:70000"], "--scheduler"),
    (["--samples", "2", "--scheduler", "http://127.0.0.1:8786"], "--scheduler"),  # not a Dask protocol
    (["--samples", "2", "--scheduler", "tcp://127.0.0.1:8786/x"], "--scheduler"),
])  # fmt: skip
def test_a_bad_argument_is_refused_first(tmp_path, capsys, nothing_starts, args, flag):
    _refused(capsys, tmp_path, args, flag)


def test_more_workers_than_the_memory_holds_are_refused(tmp_path, capsys, nothing_starts, monkeypatch):
    from designer.sweep import plan

    monkeypatch.setattr(plan, "available_memory", lambda: 3 * plan.WORKER_MEMORY + 1)
    line = _refused(capsys, tmp_path, ["--samples", "2", "--workers", "4"], "--workers")
    assert "at most 3" in line
    plan.check_arguments(2, None, 3, None)  # three fit


@pytest.mark.parametrize("grid", [
    ["u_max=-200:50:3"],            # u_max below u_min = -100 at one end
    ["u_min=-100:150:3"],           # u_min above u_max = 100 at one end
    ["T=-0.01:0.02:4"],             # a negative filter time constant
    ["input_max=-5:10:2"],          # a negative input bound
    ["state_max=0:10:3"],
    ["rho=0:10:3"],                 # rho must be > 0
    ["k=-1:-0.5:2"],
    ["u_min=-50:50:3", "u_max=0:100:3"],  # each axis alone is fine; the corner u_min = 50, u_max = 0 is not
])  # fmt: skip
def test_a_grid_point_the_spec_refuses_is_refused_first(tmp_path, capsys, nothing_starts, grid):
    line = _refused(capsys, tmp_path, ["--samples", "2", "--grid", *grid], "--grid")
    assert "the reader refuses" in line


@pytest.mark.parametrize("grid", [["rho=10:200:5"], ["u_min=-100:-10:4", "u_max=10:100:4"], ["T=0.005:0.05:3", "k=1:3:3"],
                                  ["input_max=10:1000:2"]])  # fmt: skip
def test_grids_within_the_spec_pass_the_check(tmp_path, grid):
    spec = load_spec(_spec(tmp_path))
    loop = Loop(spec, compile=False)
    check_grid(spec, parse_grid(grid, loop.param_defaults))  # no exception


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "localhost:8786", "tls://[::1]:8786",
                                     "scheduler.example.org:1", "ws://10.0.0.5:65535"])
def test_scheduler_addresses_dask_accepts_pass(address):
    check_scheduler(address)


@pytest.mark.parametrize("address", ["", ":8786", "tcp://:8786", "tcp://-host:8786", "host:0", "host:port",
                                     "tcp://127.0.0.1:8786 --x"])
def test_scheduler_addresses_that_are_not(address):
    with pytest.raises(SpecError) as exc:
        check_scheduler(address)
    assert exc.value.key == "--scheduler"


@pytest.mark.parametrize("example", ["paper_sim", "pendulum", "pneumatic_rig", "custom_fosm", "super_twisting"])
def test_every_run_time_parameter_has_its_spec_key(example):
    """spec_key maps each of the loop's run-time parameters (but Ts) to the key that sets it: a
    key the spec states holds the parameter's value; one it leaves at its default, set to twice
    that in the document, gives a loop whose parameter is twice as large."""
    spec = load_spec(EXAMPLES / f"{example}.toml")
    doc = tomllib.loads(spec.source)
    loop = Loop(spec, compile=False)
    unstated = {}
    for name, default in loop.param_defaults.items():
        key = spec_key(spec, name)
        if name == "Ts":
            assert key is None
            continue
        assert key is not None, name
        *path, last = key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        if last in node:
            assert float(node[last]) == default, (name, key)
        else:
            node[last] = 2.0 * default
            unstated[name] = 2.0 * default
    if unstated:
        changed = Loop(parse_spec(toml_dumps(doc).encode()), compile=False).param_defaults
        assert {n: changed[n] for n in unstated} == unstated


@pytest.mark.slow
def test_a_bad_scheduler_in_a_real_process(tmp_path):
    res = run_cli("sweep", _spec(tmp_path), "--samples", "2", "--scheduler", "not-an-address", "--out", tmp_path / "o")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("designer: invalid spec: --scheduler: "), res.stderr
    assert not (tmp_path / "o").exists()
