"""The command line as a user meets it: exit codes, one-line errors, nothing half-written."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLE_CHECKS, EXAMPLES, example_check_json, make_spec, need_tool, run_cli
from designer.cli import main


@EXAMPLE_CHECKS
@pytest.mark.slow
def test_check_examples_exit0(capsys):
    for ex in ("paper_sim", "pneumatic_rig"):
        example_check_json(ex)  # measured once per run; the CLI reads its results from the cache
        assert main(["check", str(EXAMPLES / f"{ex}.toml")]) == 0
        out = capsys.readouterr().out
        assert "0 error" in out and "(l.sim)" in out


@pytest.mark.slow
def test_check_json(capsys):
    assert main(["check", str(EXAMPLES / "paper_sim.toml"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [c["id"] for c in doc["checks"]][:2] == ["a", "g0"]


@pytest.mark.slow
def test_generate_then_verify(tmp_path, capsys):
    need_tool("gcc")
    out = tmp_path / "gen"
    assert main(["generate", str(EXAMPLES / "paper_sim.toml"), "--out", str(out)]) == 0
    design = ["CMakeLists.txt", "Makefile", "paper_sim.c", "paper_sim.h", "paper_sim_example.c", "paper_sim_ref.py"]
    assert sorted(p.name for p in out.iterdir()) == sorted(["manifest.json", *design])
    man = json.loads((out / "manifest.json").read_text())
    assert man["version"] and len(man["spec_sha256"]) == 64 and set(man["files"]) == set(design)
    # every check passes, each with the status that earned it
    assert {c["id"] for c in man["checks"] if c["severity"] != "pass"} == set()
    assert {c["status"] for c in man["checks"]} <= {"proven", "measured"}
    # regenerating into the same directory keeps other files and rewrites ours identically
    (out / "user_main.c").write_text("/* mine */\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["generate", str(EXAMPLES / "paper_sim.toml"), "--out", str(out)]) == 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert main(["verify", str(out)]) == 0
    assert "PASS" in capsys.readouterr().out


@pytest.mark.slow
def test_generate_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["generate", str(EXAMPLES / "paper_sim.toml"), "--out", str(f)]) == 1
    assert "not a directory" in capsys.readouterr().err


@pytest.mark.slow
def test_warning_recorded_in_manifest(tmp_path, write_spec, capsys):
    path = write_spec(make_spec(**{"controller.p": 3, "controller.q": 3, "controller.rho": 50.0,
                                   "controller.filter.k": 2.0}))  # fmt: skip
    out = tmp_path / "g"
    assert main(["generate", str(path), "--out", str(out)]) == 0
    assert "warning (j)" in capsys.readouterr().err
    man = json.loads((out / "manifest.json").read_text())
    assert {c["id"] for c in man["checks"] if c["severity"] == "warning"} >= {"j", "f"}


def test_bad_command_line():
    with pytest.raises(SystemExit) as exc:
        main(["frobnicate"])
    assert exc.value.code == 2


@pytest.mark.slow
def test_run_without_arguments_from_any_directory(tmp_path):
    """The README's main job, in a fresh directory, as a subprocess (the installed entry point)."""
    need_tool("gcc")
    exe = shutil.which("designer", path=str(Path(sys.executable).parent))
    cmd_env = dict(os.environ)
    if exe:
        import subprocess

        res = subprocess.run([exe, "run"], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=cmd_env)
    else:
        res = run_cli("run", cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "summary: paper_sim" in res.stdout and "verify PASS" in res.stdout
    out = tmp_path / "designer-out" / "paper_sim"
    assert (out / "paper_sim.c").is_file()
    html = (out / "report.html").read_text()
    figs = sorted((out / "simulation").glob("fig*.png"))
    # Figures 1-10 and the per-law panels of u and w_hat, each embedded in the one-file report
    assert len(figs) == 12 and all(f"<b>{f.name}</b>" in html for f in figs)
    for label in ("NTSM+UDE (proposed)", "FOSM", "NTSMC", "PID", "FTSMC", "CFTC", "classical UDE"):
        assert label in html and label in res.stdout
    assert html.count("<tr><td>") >= 7 + 14  # seven metric rows and the fourteen checks


@pytest.mark.slow
def test_invalid_spec_subprocess_no_traceback(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\nsample_time = -1.0\n')
    res = run_cli("check", p)
    assert res.returncode == 2
    # two independent errors, one line each: the bad sample time and the missing [controller]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 2 and "sample_time" in lines[0] and "controller" in lines[1] and "Traceback" not in res.stderr


MULTI = """name = "multi"
sample_time = 1.0e-4
[plant]
f = "0"
g = "1"
[controller]
law = "ntsm_ude"
p = 4
q = 3
rho = -1.0
[controller.filter]
order = 2
T = 0.02
k = 2.0
[actuator]
u_min = 1.0
u_max = -1.0
[simulation]
duration = 5.0
reference = "abs(t)"
colour = "red"
"""


def test_every_independent_error_at_once(tmp_path, capsys):
    p = tmp_path / "multi.toml"
    p.write_text(MULTI)
    assert main(["check", str(p)]) == 2
    keys = [ln.split(": ")[2] for ln in capsys.readouterr().err.strip().splitlines()]
    assert keys == ["controller.p", "controller.rho", "actuator.u_max", "simulation.reference", "simulation.colour"]


def test_at_most_twenty_errors_and_no_consequences(tmp_path, capsys):
    p = tmp_path / "many.toml"
    p.write_text(MULTI.split("[actuator]")[0].replace("p = 4", "p = 5").replace("rho = -1.0", "rho = 1.0")
                 + "".join(f"typo{i} = 1\n" for i in range(25)).join(["[check]\n", ""]))
    assert main(["check", str(p)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 20 and all("check.typo" in ln and "unknown key" in ln for ln in lines)
    # a bad parameter definition ends the list: f's "unknown name" would be its consequence
    p.write_text(MULTI.replace('f = "0"', 'f = "-kk*x"\n[plant.params]\nkk = "two"'))
    assert main(["check", str(p)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "plant.params.kk" in lines[0]


@pytest.mark.slow
def test_generate_loads_no_linear_analysis_to_read_cached_checks():
    """``designer generate`` after ``designer check`` reads the check results back: the modules it
    imports for that hold none of python-control, scipy.signal or matplotlib (seconds of imports
    that only a check being made needs)."""
    code = ("import sys, designer.cli, designer.app, designer.build, designer.checks; "
            "from designer.app import generate; "
            "print(sorted(m for m in ('control', 'scipy.signal', 'matplotlib') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "[]", res.stdout
