"""designer verify: C vs Python vs the symbolic model, and that a printer bug cannot pass."""

import json

import pytest

from conftest import EXAMPLES, need_tool
from designer.cli import main
from designer.codegen import printer
from designer.codegen.c import CPrinter
from designer.laws import LAWS
from designer.build import build
from designer.util.files import write_files
from designer.spec import load_spec
from designer.verification import REL_BOUND, verify


@pytest.fixture
def gen_dir(tmp_path):
    def _gen(example="paper_sim"):
        need_tool("gcc")
        spec = load_spec(EXAMPLES / f"{example}.toml")
        return write_files(build(spec).files, tmp_path / spec.name)

    return _gen


@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper_sim", "pneumatic_rig"])
def test_verify_examples(gen_dir, example):
    rep = verify(gen_dir(example))
    assert rep.ok, rep.format()
    assert rep.max_cpy_rel <= REL_BOUND and rep.max_cmodel_rel <= REL_BOUND
    assert not rep.nonfinite
    assert {"closed_loop", "random", "edge_e2", "faults", "states"} == set(rep.sequences)
    assert {r.output for r in rep.rows} >= {"u", "sigma", "w_hat"}


@pytest.mark.slow
def test_shared_printer_bug_caught_by_model(gen_dir, monkeypatch):
    """A bug in the structure both printers share makes C and Python agree -- the model catches it."""
    orig = printer.StepPrinter._print_Rational

    def off_by_ulps(self, expr):
        return orig(self, expr).replace("/", "*(1.0+1e-9)/", 1)

    monkeypatch.setattr(printer.StepPrinter, "_print_Rational", off_by_ulps)
    rep = verify(gen_dir())
    assert rep.max_cpy_rel <= REL_BOUND
    assert rep.max_cmodel_rel > REL_BOUND and not rep.ok


@pytest.mark.slow
def test_c_printer_bug_caught_by_python(gen_dir, monkeypatch):
    orig = CPrinter.literal
    monkeypatch.setattr(CPrinter, "literal", lambda self, v: orig(self, v * (1 + 1e-10) if v == 3.0 else v))
    rep = verify(gen_dir())
    assert rep.max_cpy_rel > REL_BOUND and not rep.ok


@pytest.mark.slow
def test_edited_file_is_refused(gen_dir, capsys):
    d = gen_dir()
    c = d / "paper_sim.c"
    c.write_text(c.read_text().replace("50.0", "51.0"))
    assert main(["verify", str(d)]) == 1
    assert "hash mismatch" in capsys.readouterr().err


@pytest.mark.slow
def test_verify_cli_json(gen_dir, capsys):
    d = gen_dir()
    assert main(["verify", str(d), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] and doc["bound_rel"] == REL_BOUND
    assert doc["outputs"]["u"]["c_vs_python_max_rel"] <= REL_BOUND


def test_verify_not_a_dir(tmp_path, capsys):
    assert main(["verify", str(tmp_path)]) == 1
    assert "cannot read" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("law", [k for k, law in LAWS.items() if law.defaults])  # every law the registry defaults
def test_saturated_laws_verify_with_few_boundary_samples(law, tmp_path):
    """Every law with [actuator] limits and anti-windup verifies.  The bug: PID's anti-windup
    condition e1*u - e1*u_raw > 0 is exactly 0 whenever u is not saturated, and every such sample
    was left out of the model comparison as "at a decision boundary" (94 %: verify failed)."""
    need_tool("gcc")
    from conftest import make_spec, to_toml
    from designer.laws import LAWS
    from designer.spec import parse_spec

    ctl = {"law": law, **LAWS[law].defaults} if law != "ntsm_ude" else None
    changes = {"actuator": {"u_min": -20.0, "u_max": 20.0, "anti_windup": True}}
    if ctl is not None:
        changes["controller"] = ctl
    spec = parse_spec(to_toml(make_spec(name=f"sat_{law}", **changes)).encode())
    out = write_files(build(spec, run_check=False).files, tmp_path / spec.name)
    rep = verify(out)
    assert rep.ok, rep.format()
    assert rep.decision_fraction <= 0.01
