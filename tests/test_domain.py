"""Check (dom): what verify would refuse, generate refuses first (issue 23, item 5).

A custom law whose signal or tau has a pole or a domain edge the verification sequences reach --
1/e1, sqrt(e1), log(e2), 1/(x - 1) -- is refused by check (dom), naming that signal; each such
design, generated without its checks, is indeed refused by ``verify`` (the independent verdict the
check must predict).  The examples pass, and ``designer generate`` of such a spec writes nothing.
"""

from __future__ import annotations

import pytest
from conftest import EXAMPLES, need_tool

from designer.build import build
from designer.checks.domain import domain_check
from designer.cli import main
from designer.lowering import lower
from designer.model import build_model
from designer.spec import load_spec, parse_spec
from designer.util.files import write_files
from designer.verification import verify

BASE = (EXAMPLES / "custom_fosm.toml").read_text()
TAU = 'tau = "-beta*e2 - rho*sign(sigma)"'
EXPRESSIONS = ("1/e1", "sqrt(e1)", "log(e2)", "1/(x - 1)")


def _on_tau(expr: str) -> str:
    return BASE.replace(TAU, f'tau = "-beta*e2 - rho*sign(sigma) + 0.001*({expr})"')


def _on_signal(expr: str) -> str:
    # an output of its own (every custom signal is one), read by nothing else
    return BASE.replace(TAU, f'{TAU}\nedge = "{expr}"')


def _dom(text: str):
    model = build_model(parse_spec(text.encode()))
    return domain_check(model, lower(model))


@pytest.mark.slow
@pytest.mark.parametrize("expr", EXPRESSIONS)
@pytest.mark.parametrize("where", ["tau", "signal"])
def test_a_pole_or_domain_edge_is_refused_before_verify_would(expr, where, tmp_path):
    need_tool("gcc")
    text = _on_tau(expr) if where == "tau" else _on_signal(expr)
    r = _dom(text)
    signal = "tau" if where == "tau" else "edge"
    assert r.severity == "error" and r.status == "violated", r.message
    assert f"the signal {signal} = " in r.message, r.message
    report = verify(write_files(build(parse_spec(text.encode()), run_check=False).files, tmp_path / "out"))
    assert not report.ok and (report.nominal_faults or report.nonfinite), report.format()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["custom_fosm", "custom_ntsm_ude", "paper_sim", "pneumatic_rig"])
def test_the_examples_are_defined_on_verify_s_inputs(name):
    model = build_model(load_spec(EXAMPLES / f"{name}.toml"))
    r = domain_check(model, lower(model))
    assert r.severity == "pass" and r.status == "measured", r.message


@pytest.mark.slow
def test_generate_writes_nothing_for_such_a_design(write_spec, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["generate", str(write_spec(_on_signal("sqrt(e1)"))), "--out", str(out)]) == 1
    cap = capsys.readouterr()  # a refused generate prints its check table on stderr
    lines = [ln.split() for ln in (cap.out + cap.err).splitlines() if "(dom)" in ln]
    assert lines and lines[0][0] == "error" and not out.exists()
