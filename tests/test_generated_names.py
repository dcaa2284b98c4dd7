"""No name of a spec shadows a name of the generated code (issue 23, item 5).

The identifiers the templates and printers introduce are read from the generated files themselves
-- the Python reference's module (every name its code binds or reads, by ``ast``), the C source and
header (every identifier, comments and strings left out), the test harness (whose locals once took
the states' names) -- minus the names that come from the spec.  For each that a spec could use
(an identifier of at most 31 characters; a ``_``-prefixed name of the reference stands for the
natural name it was namespaced from: ``_prm`` for ``prm``), a custom law with a signal -- or, for
the harness, a state -- of that name is either refused by the spec reader (exit 2, one line naming
the key) or generates and verifies.  ``prm``, ``st`` and ``Output`` (the names of the issue) must be
among those that generate and verify.
"""

from __future__ import annotations

import ast
import math
import re
import subprocess
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, need_tool

from designer.build import build
from designer.codegen.c import BACKEND as C
from designer.errors import SpecError
from designer.spec import parse_spec
from designer.symbolic.names import C_KEYWORDS
from designer.util.files import write_files
from designer.verification import load_generated, verify
from designer.verification import targets as vt
from designer.verification.reference import preset

pytestmark = pytest.mark.slow  # a generate and a verify per name

#: what a spec may name a gain, state or signal (designer.spec.custom)
USER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,30}\Z")
BASE = (EXAMPLES / "custom_fosm.toml").read_text()
STATEFUL = (EXAMPLES / "custom_ntsm_ude.toml").read_text()


def _ir_names(ir) -> set[str]:
    """The names in the generated code that come from the spec and the lowering (not the templates)."""
    return ({i.name for i in ir.inputs} | {p.name for p in ir.params} | {s.name for s in ir.states}
            | {o.name for o in ir.outputs} | {a.name for a in ir.body} | {d.name for d in ir.derived}
            | {c.name for c in ir.constants})  # fmt: skip


@cache
def _generated(text: str):
    b = build(parse_spec(text.encode()), run_check=False)
    return b.ir, b.files


def _python_identifiers(source: str) -> set[str]:
    """Every name the module binds or reads (not attributes): its classes, functions, arguments,
    locals, globals and imports."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Name):
            out.add(node.id)
        elif isinstance(node, ast.arg):
            out.add(node.arg)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.alias):
            out.add(node.asname or node.name.split(".")[0])
    return out


def _c_identifiers(source: str) -> set[str]:
    """Every identifier of C text, comments and string literals left out."""
    text = re.sub(r"/\*.*?\*/|//[^\n]*", " ", source, flags=re.DOTALL)
    text = re.sub(r'"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])\'', " ", text)
    return set(re.findall(r"\b[A-Za-z_]\w*\b", text)) - C_KEYWORDS


def _natural(name: str) -> str:
    """The name a spec would write for a namespaced one (``_prm`` -> ``prm``); dunders stay."""
    return name[1:] if name.startswith("_") and not name.startswith("__") else name


def template_names() -> list[str]:
    """The candidates: identifiers of the generated reference and C of two custom laws that a spec
    could give a signal."""
    names = set()
    base = _generated(BASE)[0].name
    for text in (BASE, STATEFUL):
        ir, files = _generated(text)
        py = _python_identifiers(files[f"{ir.name}_ref.py"])
        c = _c_identifiers(files[f"{ir.name}.c"] + files[f"{ir.name}.h"])
        # the design's own <name>_... identifiers, in the namespace of the design the names are tried in
        names |= {re.sub(rf"^{ir.name}_", f"{base}_", _natural(n)) for n in py | c} - _ir_names(ir)
    return sorted(n for n in names if USER_NAME.match(n))


def harness_names() -> list[str]:
    """Identifiers of the C test harness that a spec could give a state."""
    ir, _ = _generated(STATEFUL)
    text = vt.harness_source(ir, parse_spec(STATEFUL.encode()).meta)[C.file("harness", ir.name)]
    return sorted(n for n in _c_identifiers(text) - _ir_names(ir) if USER_NAME.match(n))


def _with_signal(name: str) -> str:
    return BASE.replace('sigma = "e1 + e2"', f'{name} = "e1 + e2"\nsigma = "{name}"')


def _with_state(name: str) -> str:
    # a state of that name, read by tau: it is a field of the state and an X argument of the harness
    return (STATEFUL.replace('[controller.signals]', f'{name} = {{ rate = "-{name}", init = 0.25 }}\n[controller.signals]')
            .replace('tau = "u_eq + u_n"', f'tau = "u_eq + u_n + 0.001*{name}"'))  # fmt: skip


def _refused_naming(text: str, key: str) -> bool | None:
    """True when the spec reader refuses ``text`` naming ``key`` (one line), None when it accepts it."""
    try:
        parse_spec(text.encode())
    except SpecError as exc:
        assert exc.key == key and "\n" not in str(exc), str(exc)
        return True
    return None


def test_the_issue_names_are_candidates():
    names = template_names()
    assert {"prm", "st", "Output"} <= set(names)
    assert "sigma" not in names and "x" not in names  # the spec's own names are not the templates'


@pytest.mark.parametrize("name", template_names())
def test_a_signal_named_like_the_generated_code_generates_and_verifies(name, tmp_path):
    text = _with_signal(name)
    if _refused_naming(text, f"controller.signals.{name}"):
        assert name not in ("prm", "st", "Output"), f"{name} is namespaced: the spec must not lose it"
        return
    b = build(parse_spec(text.encode()), run_check=False)
    report = verify(write_files(b.files, tmp_path / "out"))
    assert report.ok, report.format()


def _harness_rows(gen, tmp_path, rows, states):
    run, _ = vt.build_harness(gen, vt.Target("host", "host", None, None, None), tmp_path)
    lines = []
    for st, r in zip(states, rows):
        lines.append("X " + " ".join(float(v).hex() for v in st))
        lines.append("S " + " ".join(float(v).hex() for v in r[:5]) + f" {int(r[5])}")
    res = subprocess.run(run, input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    return [[float.fromhex(v) if "x" in v or v in ("inf", "-inf", "nan") else float(v) for v in ln.split()[1:]]
            for ln in res.stdout.splitlines()]  # fmt: skip


@pytest.mark.parametrize("name", harness_names())
def test_a_state_named_like_a_harness_local_is_set_by_the_harness(name, tmp_path):
    """The harness's X command sets every state, whatever the states are called: its answers to
    X + S equal the Python reference's with the same state set before the step."""
    need_tool("gcc")
    text = _with_state(name)
    if _refused_naming(text, f"controller.states.{name}"):
        return
    b = build(parse_spec(text.encode()), run_check=False)
    gen = load_generated(write_files(b.files, tmp_path / "out"))
    snames = [s.name for s in gen.ir.states]
    assert name in snames
    rng = np.random.default_rng(3)
    rows = np.column_stack([rng.normal(0, 0.3, (12, 5)), rng.integers(0, 2, 12)])
    states = rng.normal(0, 0.5, (12, len(snames)))
    with tempfile.TemporaryDirectory() as work:
        got = _harness_rows(gen, Path(work), rows, states)
    ctrl = gen.reference.Controller()
    for st, r, c in zip(states, rows, got):
        preset(ctrl.state, snames, st)
        want = [float(v) for v in ctrl.step(*r[:5], ude_enable=int(r[5]))]
        assert all(a == w or (math.isnan(a) and math.isnan(w)) for a, w in zip(c, want)), (name, c, want)
