"""precision = "float32": float code, clean under the float warnings, within its derived bound."""

import subprocess

import pytest

from conftest import EXAMPLES, need_tool
from designer.codegen.c import CPrinter
from designer.build import build
from designer.util.files import write_files
from designer.spec import parse_spec
from designer.verification import verify
from designer.util.cc import flags

#: the project's flags (designer/util/cc.py), the float-conversion warnings among them
FLAGS = list(flags("std", "warnings", "warnings_extra", "exact"))


def f32_spec(example="paper_sim"):
    text = (EXAMPLES / f"{example}.toml").read_text()
    text = text.replace(f'name = "{example}"', f'name = "{example}_f32"\nprecision = "float32"', 1)
    return parse_spec(text.encode())


@pytest.fixture
def f32_dir(tmp_path):
    def gen(example="paper_sim"):
        spec = f32_spec(example)
        return spec, write_files(build(spec).files, tmp_path / spec.name)

    return gen


@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper_sim", "pendulum"])
def test_float_code_is_float(f32_dir, example, tmp_path):
    need_tool("gcc")
    spec, out = f32_dir(example)
    src = (out / f"{spec.name}.c").read_text()
    assert "cbrtf(" in src  # p/q = 5/3: the one root of the step, the float libm function
    for fn in ("pow(", "cbrt(", "sqrt(", "sin(", "fabs("):
        assert f" {fn}" not in src and f"({fn}" not in src, fn  # no double function anywhere
    assert "double" not in src and "double" not in (out / f"{spec.name}.h").read_text()
    res = subprocess.run(["gcc", *FLAGS, "-c", str(out / f"{spec.name}.c"), "-o", str(tmp_path / "x.o")],
                         capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper_sim", "pendulum"])
def test_float32_within_derived_bound(f32_dir, example):
    need_tool("gcc")
    _, out = f32_dir(example)
    rep = verify(out)
    assert rep.ok, rep.format()
    assert 0 < rep.max_bound_ratio <= 1.0
    assert rep.float_bound["u"][0] > 0  # float really differs from double: the bound is exercised
    assert "derived bound" in rep.format()


@pytest.mark.slow
def test_float32_wrong_constant_is_caught(f32_dir, monkeypatch):
    need_tool("gcc")
    orig = CPrinter.literal
    monkeypatch.setattr(CPrinter, "literal", lambda self, v: orig(self, v * (1 + 1e-5) if v == 3.0 else v))
    _, out = f32_dir()
    rep = verify(out)
    assert not rep.ok and rep.max_bound_ratio > 1.0
