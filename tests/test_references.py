"""Set-point and step references (issue 14, item 5): simulate and verify a design that holds a
position, and one that changes it with step(t - t0)."""

import json

import numpy as np
import pytest

from conftest import make_spec, need_tool, to_toml
from designer.cli import main
from designer.engine import Loop
from designer.errors import SpecError
from designer.spec import parse_spec

#: compiles, cross-builds or runs whole commands: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

SHORT = {"duration": 4.0, "x0": 0.0, "y0": 0.0}


def _spec(reference, **sim):
    return make_spec(name="setp", simulation=dict(SHORT, reference=reference, **sim))


@pytest.mark.parametrize("reference", ["0.5", "0.5 + 0*t", "-0.25"])
def test_set_point_simulates_and_generates(reference, tmp_path, capsys):
    """The bug: a constant reference left t unused in <name>_sim.c, which -Werror refused."""
    need_tool("gcc")
    path = tmp_path / "s.toml"
    path.write_text(to_toml(_spec(reference)))
    assert main(["simulate", str(path), "--out", str(tmp_path / "sim")]) == 0, capsys.readouterr().err
    m = json.loads((tmp_path / "sim" / "metrics.json").read_text())["laws"]["ntsm_ude"]
    assert m["settling_time"] is not None and m["settling_time"] < 4.0  # a set-point settles
    assert main(["generate", str(path), "--out", str(tmp_path / "gen")]) == 0
    assert main(["verify", str(tmp_path / "gen")]) == 0


def test_no_reference_is_zero():
    spec = parse_spec(to_toml(make_spec(simulation=dict(SHORT))).encode())
    assert spec.simulation.reference == 0


def test_step_reference_jumps_and_its_derivatives_are_zero():
    """x_d of step(t - 1): the logged reference against the closed form written here."""
    need_tool("gcc")
    doc = _spec("0.3 + 0.2*step(t - 1) - 0.4*step(t - 2.5)")
    doc["simulation"]["x0"] = 0.3  # at rest on the first set-point
    spec = parse_spec(to_toml(doc).encode())
    loop = Loop(spec)
    n = int(round(SHORT["duration"] / spec.sample_time))
    log = loop.run(n, cols=("t", "xd", "xd_dot", "xd_ddot", "e1"))
    t = log[:, 0]
    expect = 0.3 + 0.2 * (t - 1 > 0) - 0.4 * (t - 2.5 > 0)
    assert np.array_equal(log[:, 1], expect)
    assert not log[:, 2].any() and not log[:, 3].any()
    # the loop follows each step: within 2 % of the step's size 1.5 s after it
    for t_end, size in ((2.5, 0.2), (4.0, 0.4)):
        k = int(round(t_end / spec.sample_time)) - 1
        assert abs(log[k, 4]) < 0.02 * size, (t_end, log[k, 4])
    assert np.max(np.abs(log[t < 1.0, 4])) < 1e-9  # nothing moves before the first step


def test_step_times_a_smooth_function():
    """step(t - 1)*sin(t): between the jumps the derivatives are the smooth function's."""
    need_tool("gcc")
    spec = parse_spec(to_toml(_spec("step(t - 1)*sin(t) + 0.1*step(2 - t)")).encode())
    log = Loop(spec).run(int(round(3.0 / spec.sample_time)), cols=("t", "xd", "xd_dot", "xd_ddot"))
    t = log[:, 0]
    on = (t - 1 > 0).astype(float)
    np.testing.assert_allclose(log[:, 1], on * np.sin(t) + 0.1 * (2 - t > 0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(log[:, 2], on * np.cos(t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(log[:, 3], -on * np.sin(t), rtol=0, atol=1e-15)


@pytest.mark.parametrize("reference", ["abs(t)", "sign(t - 1)", "step(t, 1)", "step()"])
def test_references_that_are_refused(reference):
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(_spec(reference)).encode())
    assert exc.value.key == "simulation.reference"
