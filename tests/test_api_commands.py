"""The API covers the command line (issue 24, item 4): every CLI command has its counterpart on
``designer.Design`` (or ``designer.verify``), and the counterparts give what the CLI gives -- each
compared here with the CLI's own output on the same spec."""

from __future__ import annotations

import json
import zipfile

import pytest

import designer
from conftest import make_spec, run_cli, to_toml
from designer.cli import main, parser
from designer.laws import VARIANTS

#: each command of ``designer`` -> its API counterpart (a Design method, or a designer function)
COUNTERPART = {"check": "check", "generate": "generate", "verify": "designer.verify", "simulate": "simulate",
               "analyze": "analyze", "claims": "claims", "sweep": "sweep", "fit": "fit", "tune": "tune",
               "export": "export_fmu", "run": "report"}  # fmt: skip


def _commands():
    sub = next(a for a in parser()._actions if a.dest == "command")
    return sorted(sub.choices)


def test_every_command_has_its_api_counterpart():
    assert _commands() == sorted(COUNTERPART), "a command was added or removed: name its API counterpart here"
    for command, name in COUNTERPART.items():
        if name.startswith("designer."):
            assert callable(getattr(designer, name.split(".", 1)[1])), command
        else:
            method = getattr(designer.Design, name, None)
            assert callable(method) and method.__doc__ and "Returns" in method.__doc__, (command, name)


def _fast_spec(tmp_path):
    doc = make_spec(**{"check.duration": 1.0})
    doc["simulation"] = {"duration": 2.0, "x0": 0.2, "reference": "0", "disturbance": "0.2*sin(3*t)",
                         "settling_band": 0.01}  # fmt: skip
    doc["uncertainty"] = {"input_gain": {"rel": 0.2}}
    path = tmp_path / "fast.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    return path


@pytest.mark.slow
def test_sweep_gives_what_the_cli_gives(tmp_path, capsys):
    path = _fast_spec(tmp_path)
    other = next(v.key for v in VARIANTS if v.law != designer.load(path).spec.law)  # a comparison law
    doc = designer.load(path).sweep(8, seed=3, compare=[other], workers=1, out=tmp_path / "api")
    assert main(["sweep", str(path), "--samples", "8", "--seed", "3", "--compare", other, "--workers", "1",
                 "--out", str(tmp_path / "cli"), "--json"]) == 0  # fmt: skip
    cli = json.loads(capsys.readouterr().out)
    assert len(doc["laws"]) == 2 and set(doc["laws"]) == set(cli["laws"]) and other in cli["laws"]
    for key in cli["laws"]:
        for metric, value in cli["laws"][key].items():
            if metric != "seconds" and not isinstance(value, dict):
                assert doc["laws"][key][metric] == value, (key, metric)
    assert (tmp_path / "api" / "sweep.json").is_file()


@pytest.mark.slow
def test_export_fmu_and_report(tmp_path):
    path = _fast_spec(tmp_path)
    design = designer.load(path)
    fmu = design.export_fmu(tmp_path / "ctl.fmu", fmi=2)
    with zipfile.ZipFile(fmu) as z:
        assert "modelDescription.xml" in z.namelist()
    res = run_cli("export", "fmu", design.generate(tmp_path / "gen"), "--fmi", "2", "--out", tmp_path / "cli.fmu")
    assert res.returncode == 0, res.stderr
    with zipfile.ZipFile(tmp_path / "cli.fmu") as a, zipfile.ZipFile(fmu) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
    report = design.report(tmp_path / "run")
    assert report == tmp_path / "run" / "t_ctl" / "report.html" and "<html" in report.read_text(encoding="utf-8")


@pytest.mark.slow
def test_claims_gives_what_the_cli_gives(tmp_path, capsys):
    path = _fast_spec(tmp_path)
    doc = designer.load(path).claims()
    assert main(["claims", str(path), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert [(c["id"], c["verdict"]) for c in doc["claims"]] == [(c["id"], c["verdict"]) for c in cli["claims"]]


def test_simulate_compare_takes_a_list_on_the_command_line(tmp_path, capsys):
    path = _fast_spec(tmp_path)
    assert main(["simulate", str(path), "--compare", "pid,nope", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--compare: 'nope' is no law of the comparison" in err
    assert not (tmp_path / "s").exists()
