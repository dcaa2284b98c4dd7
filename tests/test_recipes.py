"""CONTRIBUTING.md's recipes, executed (issue 25, item 6): each recipe's code blocks are read out of
CONTRIBUTING.md and applied to a copy of the package (``designer/`` and ``templates/``, run with
``PYTHONPATH`` at the copy), so the text cannot drift from what works.

The blocks a recipe section holds, by their info string:

* ```` ```python title="designer/<path>.py" ```` -- a new module, written at that path (its
  package folder made where it is new); ```` ```jinja title="templates/<path>" ```` -- a new
  template, the same way;
* ```` ```python title="<registry file>: the last entry of <NAME>" ```` -- lines added as the last
  entries of the tuple (or dict) ``NAME`` of that file;
* ```` ```toml title="<name>.toml" ```` -- a spec, written beside the copy;
* ```` ```console ```` -- the commands, one ``$ designer ...`` a line, run in that order: each must
  exit 0.

The law recipe's example (a linear sliding surface on the double integrator) then has to regulate:
its simulated ``max|u|`` and ``l2(e1)`` are compared with the sampled loop written out here.  The
backend recipe's example (the run-time parameters as JSON) has to write the spec's gains, be
listed in the manifest, and be verified: ``verify`` refuses the directory once that file is
changed.
"""

from __future__ import annotations

import ast
import json
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import ROOT, need_tool
from test_docs import FENCE

CONTRIBUTING = ROOT / "CONTRIBUTING.md"
TITLE = re.compile(r'^\s*(?P<lang>\w+)\s+title="(?P<title>[^"]+)"')
REGISTRY_ENTRY = re.compile(r"^(?P<file>\S+\.py): the last entry of (?P<name>\w+)$")


def recipe(heading: str) -> list[tuple[str, str, str]]:
    """``(language, title, text)`` of each code block of the section ``## <heading>``, in order
    (``title`` empty for an untitled block; the text without the list item's indentation)."""
    text = CONTRIBUTING.read_text(encoding="utf-8")
    start = text.index(f"## {heading}\n")
    end = text.find("\n## ", start + 1)
    section = text[start:end if end >= 0 else len(text)]
    out = []
    for m in FENCE.finditer(section):
        info = TITLE.match(m["info"])
        lang = info["lang"] if info else m["info"].strip()
        body = "".join(line.removeprefix(m["ind"]) for line in m["body"].splitlines(keepends=True))
        out.append((lang, info["title"] if info else "", body))
    return out


def _append_entries(path: Path, name: str, lines: str) -> None:
    """``lines`` as the last entries of the tuple/dict literal assigned to ``name`` in ``path``."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    node = next(n for n in tree.body if isinstance(n, (ast.Assign, ast.AnnAssign))
                and any(isinstance(t, ast.Name) and t.id == name for t in getattr(n, "targets", [getattr(n, "target", None)])))
    closing = node.value.end_lineno  # the line of the literal's closing bracket
    rows = source.splitlines(keepends=True)
    rows[closing - 1:closing - 1] = [lines if lines.endswith("\n") else lines + "\n"]
    path.write_text("".join(rows), encoding="utf-8")


def apply(blocks, copy: Path, workdir: Path) -> list[list[str]]:
    """Apply a recipe's blocks to the package copy ``copy`` (module docstring); returns its
    commands, each as an argument list after ``designer``."""
    commands = []
    for lang, title, text in blocks:
        entry = REGISTRY_ENTRY.match(title)
        if lang == "python" and entry:
            _append_entries(copy / entry["file"], entry["name"], text)
        elif (lang == "python" and title.startswith("designer/")) or (lang == "jinja" and title.startswith("templates/")):
            target = copy / title
            assert not target.exists(), f"the recipe's new file {title} exists already"
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8")
        elif lang == "toml" and title.endswith(".toml"):
            (workdir / title).write_text(text, encoding="utf-8")
        elif lang == "console":
            for line in text.splitlines():
                if line.startswith("$ "):
                    tool, *args = shlex.split(line[2:])
                    assert tool == "designer", line
                    commands.append(args)
        else:
            raise AssertionError(f"a recipe block this test does not know how to apply: {lang} {title!r}")
    return commands


def package_copy(tmp_path: Path) -> Path:
    """designer/ and templates/ copied to ``tmp_path/pkg`` (no bytecode)."""
    copy = tmp_path / "pkg"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "designer", copy / "designer", ignore=ignore)
    shutil.copytree(ROOT / "templates", copy / "templates", ignore=ignore)
    return copy


def run(args, copy: Path, workdir: Path) -> subprocess.CompletedProcess:
    """``designer <args>`` in ``workdir`` with the copy first on the path."""
    env = dict(os.environ, PYTHONPATH=str(copy))
    return subprocess.run([sys.executable, "-m", "designer", *args], cwd=workdir, env=env, capture_output=True, check=False,
                          text=True, timeout=900)  # fmt: skip


def run_all(commands, copy: Path, workdir: Path) -> list[subprocess.CompletedProcess]:
    """Every command, each of which must exit 0 without a traceback."""
    outputs = []
    for args in commands:
        res = run(args, copy, workdir)
        assert res.returncode == 0, f"designer {' '.join(args)}: exit {res.returncode}\n{res.stdout[-3000:]}\n" \
                                    f"{res.stderr[-3000:]}"
        assert "Traceback" not in res.stderr, res.stderr[-3000:]
        outputs.append(res)
    return outputs


def sampled_loop(spec: dict, law: str):
    """``(max|u|, l2(e1))`` of the recipe's law on the double integrator, sampled at Ts: u held
    over each sample (the plant x'' = u integrated exactly), ``tau = -c e2 - K (e2 + c e1)`` for the
    regulation the spec asks for (reference and disturbance 0), l2 as the metrics define it."""
    ctl, sim = spec["controller"], spec["simulation"]
    assert ctl["law"] == law and sim["reference"] == "0" and sim["disturbance"] == "0"
    c, K, ts = ctl["c"], ctl["K"], spec["sample_time"]
    n = round(sim["duration"] / ts)
    x, y = sim["x0"], sim.get("y0", 0.0)
    max_u, sum_e2 = 0.0, 0.0
    for _ in range(n):
        sum_e2 += x * x
        u = -c * y - K * (y + c * x)
        max_u = max(max_u, abs(u))
        x, y = x + ts * y + 0.5 * ts * ts * u, y + ts * u
    return max_u, math.sqrt(sum_e2 * ts / (n * ts)), x


@pytest.mark.slow
def test_the_law_recipe(tmp_path):
    """A new law exactly as CONTRIBUTING.md adds it -- one module, one registry line -- goes
    through check, generate, verify and simulate, and its simulated loop regulates as the sampled
    loop written here does (and as the closed form says: the poles -c and -K)."""
    need_tool("gcc")
    blocks = recipe("Recipe: a new law")
    copy = package_copy(tmp_path)
    workdir = tmp_path / "work"
    workdir.mkdir()
    commands = apply(blocks, copy, workdir)
    assert [a[0] for a in commands] == ["check", "generate", "verify", "simulate"], commands
    modules = [t for lang, t, _ in blocks if lang == "python" and not REGISTRY_ENTRY.match(t)]
    assert len(modules) == 1, "a new law is one module"
    assert len([t for _, t, _ in blocks if REGISTRY_ENTRY.match(t)]) == 1, "and one registry line"
    registry_line = next(text for _, t, text in blocks if REGISTRY_ENTRY.match(t))
    assert len(registry_line.strip().splitlines()) == 1

    outputs = run_all(commands, copy, workdir)

    spec_file = next(t for lang, t, _ in blocks if lang == "toml")
    spec = tomllib.loads((workdir / spec_file).read_text(encoding="utf-8"))
    law = spec["controller"]["law"]
    metrics = json.loads(outputs[-1].stdout)["laws"][law]
    max_u, l2, e1_end = sampled_loop(spec, law)
    assert metrics["finite"] and metrics["fault_samples"] == 0
    assert metrics["max_abs_u"] == pytest.approx(max_u, rel=1e-12)  # u(0) = -K c x0
    assert metrics["l2"] == pytest.approx(l2, rel=1e-6)
    # and the loop converges: the closed form's slowest mode e^(-c t) has left e1 at e^(-c T_f) of x0
    c, K, tf, x0 = spec["controller"]["c"], spec["controller"]["K"], spec["simulation"]["duration"], spec["simulation"]["x0"]
    closed = x0 * (K * math.exp(-c * tf) - c * math.exp(-K * tf)) / (K - c)
    assert abs(e1_end) == pytest.approx(abs(closed), rel=0.05) and abs(e1_end) < 1e-2 * x0
    assert metrics["settling_time"] is not None


@pytest.mark.slow
def test_the_backend_recipe(tmp_path):
    """A new backend exactly as CONTRIBUTING.md adds it -- one package, one templates folder, one
    registry line -- writes its file beside the C and the Python (the spec's run-time gains, as
    JSON), the manifest lists it, and verify accepts the directory and refuses it once the file
    is changed."""
    need_tool("gcc")
    blocks = recipe("Recipe: a new backend")
    copy = package_copy(tmp_path)
    workdir = tmp_path / "work"
    workdir.mkdir()
    commands = apply(blocks, copy, workdir)
    assert [a[0] for a in commands] == ["generate", "verify"], commands
    titles = [t for _, t, _ in blocks if not REGISTRY_ENTRY.match(t)]
    package = {Path(t).parent for t in titles if t.startswith("designer/codegen/")}
    assert len(package) == 1 and len({Path(t).parent for t in titles if t.startswith("templates/")}) == 1
    registry_line = next(text for _, t, text in blocks if REGISTRY_ENTRY.match(t))
    assert len(registry_line.strip().splitlines()) == 1
    run_all(commands, copy, workdir)

    spec = tomllib.loads((workdir / next(t for lang, t, _ in blocks if lang == "toml")).read_text(encoding="utf-8"))
    out = workdir / commands[0][commands[0].index("--out") + 1]
    name = spec["name"]
    written = sorted(p.name for p in out.iterdir())
    added = [f for f in written if f.endswith(".json") and f != "manifest.json"]
    assert len(added) == 1, written
    doc = json.loads((out / added[0]).read_text(encoding="utf-8"))
    assert doc["name"] == name and any("DO NOT EDIT" in line for line in doc["generated"])
    gains = {k: v for k, v in spec["controller"].items() if k != "law"}
    assert {k: doc["params"][k]["value"] for k in gains} == gains
    manifest = (out / "manifest.json").read_text(encoding="utf-8")
    assert added[0] in manifest

    changed = (out / added[0]).read_text(encoding="utf-8").replace(repr(float(next(iter(gains.values())))), "1.5", 1)
    (out / added[0]).write_text(changed, encoding="utf-8")
    res = run(commands[1], copy, workdir)
    said = res.stdout + res.stderr
    assert res.returncode != 0 and "Traceback" not in res.stderr and added[0] in said, said[-3000:]
