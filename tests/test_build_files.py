"""The build files a design ships (issue 24 item 7): ``CMakeLists.txt`` and ``Makefile`` build the
controller as a static library and the example program, which steps the controller at Ts against
the nominal plant and prints the final error.

Each build runs on a clean copy of the committed generated/ directory (which a test holds to
regeneration), and its printed error is compared with a loop written here: the generated Python
reference stepped against the plant integrated by forward Euler in this file.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess

import pytest

from designer.build import build
from designer.codegen.python.load import load_reference
from designer.spec import parse_spec

from conftest import ROOT, make_spec, need_tool, run_cli, to_toml

GENERATED = ROOT / "generated"
_PRINTED = re.compile(r"x - x_d = (\S+) after (\S+) s \((\d+) samples of Ts = (\S+) s\), (\d+) faulted")


def _copy(name, tmp_path):
    out = tmp_path / name
    shutil.copytree(GENERATED / name, out)
    return out


def _run(argv, cwd):
    res = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"{' '.join(map(str, argv))}: exit {res.returncode}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"
    return res.stdout


def _printed(out: str):
    m = _PRINTED.search(out)
    assert m, out
    return float(m[1]), float(m[2]), int(m[3]), float(m[4]), int(m[5])


def _paper_loop(ref_text: str) -> float:
    """examples/paper_sim.toml's [simulation], written out: x' = y, y' = u + w(t) (f = 0, g = 1),
    w = 0.5 + 0.5 sin 2t + 0.3 sin 5t, x_d = sin t, from x = 0.5, y = 0, 20 s at Ts = 1e-4 by
    forward Euler with u held; the controller is the generated Python reference."""
    ctl = load_reference(ref_text, "paper_sim").Controller()
    ts, n = 1e-4, 200000
    x, y = 0.5, 0.0
    for k in range(n):
        t = k * ts
        out = ctl.step(x, y, math.sin(t), math.cos(t), -math.sin(t))
        assert out.fault == 0, k
        w = 0.5 + 0.5 * math.sin(2.0 * t) + 0.3 * math.sin(5.0 * t)
        x, y = x + ts * y, y + ts * (out.u + w)
    return x - math.sin(n * ts)


@pytest.mark.slow
@pytest.mark.parametrize("tool", ["cmake", "make"])
def test_the_paper_example_builds_and_its_program_prints_the_loops_error(tool, tmp_path):
    need_tool(tool)
    need_tool("cc")
    d = _copy("paper_sim", tmp_path)
    if tool == "cmake":
        _run(["cmake", "-S", ".", "-B", "build"], d)
        _run(["cmake", "--build", "build"], d)
    else:
        _run(["make"], d)
    program = d / "build" / "paper_sim_example"
    assert program.is_file(), sorted(p.name for p in (d / "build").iterdir())
    error, duration, samples, ts, faults = _printed(_run([str(program)], d))
    assert (duration, samples, ts, faults) == (20.0, 200000, 1e-4, 0)
    want = _paper_loop((d / "paper_sim_ref.py").read_text(encoding="utf-8"))
    # printf's %.6g: six significant digits of the same loop (the C and the reference agree to 0 ulp)
    assert error == pytest.approx(want, rel=1e-5, abs=1e-12), (error, want)
    # the build wrote only under build/, and verify still accepts the directory (build/ is the user's)
    assert sorted(p.name for p in d.iterdir()) == sorted(["build", *(p.name for p in (GENERATED / "paper_sim").iterdir())])
    res = run_cli("verify", d)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]


@pytest.mark.slow
def test_the_rig_builds_with_its_fixed_rate_entry(tmp_path):
    """[io]: the library holds the ISR too; the example's run on the nominal plant ends finite,
    without a fault, in the 5 mm band the example states."""
    need_tool("make")
    d = _copy("pneumatic_rig", tmp_path)
    make = (d / "Makefile").read_text(encoding="utf-8")
    assert "$(BUILD)/pneumatic_rig_isr.o" in make
    _run(["make"], d)
    assert (d / "build" / "libpneumatic_rig.a").is_file()
    error, duration, samples, ts, faults = _printed(_run([str(d / "build" / "pneumatic_rig_example")], d))
    assert faults == 0 and abs(error) < 5e-3 and samples == round(duration / ts)


@pytest.mark.slow
def test_a_float32_design_without_simulation_builds_and_starts_from_its_first_check_error(tmp_path):
    """Without [simulation]: 1 s from the first [check] initial error (x_d = 0); float32 inputs
    are cast from the double plant; the Makefile's flags are verify's (-Werror: no warning)."""
    need_tool("make")
    spec = parse_spec(to_toml(make_spec(name="f32_demo", precision="float32")).encode("utf-8"))
    assert spec.simulation is None
    files = build(spec, run_check=False).files
    d = tmp_path / "f32_demo"
    d.mkdir()
    for name, body in files.items():
        (d / name).write_text(body, encoding="utf-8")
    _run(["make"], d)
    error, duration, samples, ts, faults = _printed(_run([str(d / "build" / "f32_demo_example")], d))
    assert (duration, samples, faults) == (1.0, 10000, 0)
    e0 = spec.check.initial_errors[0][0]
    assert abs(error) < abs(e0), (error, e0)  # the loop reduced the start's error within 1 s
