"""The documentation (README.md and the mkdocs site under docs/).

* the site builds with ``mkdocs build --strict`` (every link and anchor between pages resolves,
  the API reference renders from the docstrings);
* README.md stays at most 10 KB (the rest lives in docs/);
* every full spec on the pages goes through the whole job: a fenced block opened as
  ```` ```toml title="NAME.toml" ```` is a complete spec a reader may save and run, so
  ``designer check``, ``generate``, ``verify``, ``simulate`` and ``analyze`` must succeed on it
  (untitled toml blocks are fragments and are not run);
* every relative link of README.md and docs/*.md points to a file that exists (and, for a
  heading anchor in README.md, to a heading that exists).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

import designer
from conftest import IN_CI, ROOT
from designer.cli import main

DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = sorted(DOCS.glob("*.md"))
README_MAX_BYTES = 10 * 1024

#: a fenced code block (at any indentation, closed by the same fence at the same indentation)
FENCE = re.compile(r"^(?P<ind>[ \t]*)(?P<fence>```+|~~~+)(?P<info>[^\n]*)\n(?P<body>.*?)^(?P=ind)(?P=fence)[ \t]*$",
                   re.M | re.S)  # fmt: skip
#: the info string of a full spec: toml with a title naming the file
SPEC_INFO = re.compile(r'^\s*toml\b.*\btitle="(?P<name>[^"]+\.toml)"')
#: inline code spans (links inside them are text)
CODE_SPAN = re.compile(r"(`+)(?:.+?)\1", re.S)
#: [text](target) and ![alt](target); the target up to a space (a title may follow) or ")"
LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?(?P<target>[^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^#{1,6}[ \t]+(?P<text>.+?)[ \t]*#*[ \t]*$", re.M)


def _files():
    return [README, *PAGES]


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def spec_blocks():
    """(file, title, TOML text) of every full spec in README.md and docs/*.md."""
    out = []
    for path in _files():
        for m in FENCE.finditer(path.read_text(encoding="utf-8")):
            info = SPEC_INFO.match(m["info"])
            if info:
                ind = m["ind"]
                body = "".join(line.removeprefix(ind) for line in m["body"].splitlines(keepends=True))
                out.append((_rel(path), info["name"], body))
    return out


def _prose(text: str) -> str:
    """The text without its code blocks and code spans (what a renderer reads links from)."""
    return CODE_SPAN.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """Python-Markdown's toc slug of a heading (as mkdocs makes the anchors)."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(path: Path) -> set:
    return {slug(m["text"]) for m in HEADING.finditer(FENCE.sub("", path.read_text(encoding="utf-8")))}


def test_pages_exist():
    names = {p.name for p in PAGES}
    for page in ("index.md", "getting-started.md", "spec.md", "checks.md", "laws.md", "c-integration.md",
                 "analysis.md", "simulation.md", "validation.md", "robustness.md", "api.md", "paper.md",
                 "contract.md"):  # fmt: skip
        assert page in names, f"docs/{page} is missing"
    assert (ROOT / "mkdocs.yml").is_file()


def test_readme_at_most_10_kb():
    size = README.stat().st_size
    assert size <= README_MAX_BYTES, f"README.md is {size} bytes (at most {README_MAX_BYTES}): move content to docs/"


def test_readme_keeps_the_two_commands():
    """.ci/run runs the README's test command; both commands stay in the README."""
    text = README.read_text(encoding="utf-8")
    assert "python3 -m venv .venv && . .venv/bin/activate && pip install . && designer run" in text
    assert 'python3 -m venv .venv && . .venv/bin/activate && pip install ".[test]" && pytest' in text


def test_there_are_full_specs():
    names = [(f, n) for f, n, _ in spec_blocks()]
    assert ("docs/getting-started.md", "msd.toml") in names, names
    assert ("docs/getting-started.md", "joint.toml") in names, names  # the second design: set-points, [units]
    assert any(f == "README.md" for f, _ in names), names


#: the pages whose full specs ``designer analyze`` runs on through the command line (the measured
#: margins and (T, k) map: half a minute each); the others' analysis is the linear one of the
#: Python API (``Design.analyze(measure=False)``, a second), to keep the test within minutes
CLI_ANALYZE = ("docs/getting-started.md",)


def _cli(argv, capsys, where, name):
    code = main(argv)
    out = capsys.readouterr()
    assert code == 0, (f"{where}: {name}: designer {' '.join(argv)}: exit {code}\n"
                       f"{out.out[-3000:]}\n{out.err[-2000:]}")  # fmt: skip
    return out.out


@pytest.mark.slow
@pytest.mark.parametrize("where,name,text", [pytest.param(*b, id=f"{b[0]}:{b[1]}") for b in spec_blocks()])
def test_full_spec_runs(where, name, text, tmp_path, monkeypatch, capsys):
    """A spec the docs tell the reader to save goes through what the docs tell them to do with
    it: ``check`` (exit 0: no error), ``generate``, ``verify`` (the C agrees with the Python
    reference and the model), ``simulate`` (finite, settled in its band) and ``analyze``."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    spec_name = designer.load(path).spec.name

    checked = _cli(["check", str(path)], capsys, where, name)
    _the_page_states_the_check_summary(where, name, checked)

    _cli(["generate", str(path), "--out", "gen"], capsys, where, name)
    for f in (f"{spec_name}.h", f"{spec_name}.c", f"{spec_name}_ref.py", "manifest.json"):
        assert (tmp_path / "gen" / f).is_file(), f"{where}: {name}: generate wrote no {f}"
    out = _cli(["verify", "gen"], capsys, where, name)
    assert "PASS" in out, f"{where}: {name}: verify printed no PASS:\n{out[-2000:]}"

    _cli(["simulate", str(path), "--out", "sim"], capsys, where, name)
    metrics = json.loads((tmp_path / "sim" / "metrics.json").read_text(encoding="utf-8"))
    for law, m in metrics["laws"].items():
        assert m["finite"], f"{where}: {name}: {law} diverged at sample {m['diverged_at_sample']}"
        assert m["settling_time"] is not None, f"{where}: {name}: {law} never settled in {m['settling_band']}"
    assert (tmp_path / "sim" / "fig01_x.png").is_file()

    if where in CLI_ANALYZE:
        _cli(["analyze", str(path), "--out", "an"], capsys, where, name)
        analysis = json.loads((tmp_path / "an" / "analysis.json").read_text(encoding="utf-8"))
        assert analysis["describing_function"], f"{where}: {name}: analyze measured no describing function"
    else:
        analysis = designer.load(path).analyze(measure=False, out=tmp_path / "an")
        assert (tmp_path / "an" / "analysis.json").is_file()
    assert analysis["closed_loop_stable"] is True, f"{where}: {name}: the linearised loop is not stable"


_SUMMARY = re.compile(r"(\d+) pass(?:, (\d+) warning, (\d+) error(?: \((\d+) proven, (\d+) measured\))?)?")


def _the_page_states_the_check_summary(where, name, output):
    """Each figure a page gives after ``designer check <name>`` (the first ``N pass`` summary within
    the next 2000 characters) is the one this run prints: none is written by hand from a run."""
    got = _SUMMARY.findall(output.strip().splitlines()[-1])
    assert got, f"{where}: {name}: no summary line in the check output"
    want = got[0]
    page = (ROOT / where).read_text(encoding="utf-8")
    for m in re.finditer(rf"designer check {re.escape(name)}", page):
        stated = _SUMMARY.search(page, m.end(), m.end() + 2000)
        if stated is None:
            continue
        for said, measured in zip(stated.groups(), want):
            assert said is None or said == measured, (
                f"{where}: {name}: the page says {stated.group(0)!r}, designer check prints {output.strip().splitlines()[-1]!r}")


def test_cli_analyze_covers_a_page():
    """The command-line ``analyze`` runs on at least one full spec of the docs (the others may
    take the API's linear analysis)."""
    assert any(where in CLI_ANALYZE for where, _, _ in spec_blocks()), CLI_ANALYZE


def _links(path: Path):
    for m in LINK.finditer(_prose(path.read_text(encoding="utf-8"))):
        target = m["target"]
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("//"):
            continue  # http:, https:, mailto: ... are not files
        yield target


@pytest.mark.parametrize("path", _files(), ids=_rel)
def test_relative_links_resolve(path):
    broken = []
    for target in _links(path):
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / file_part).resolve()
        if not dest.exists():
            broken.append(f"{target}: no such file {dest}")
        elif anchor and path == README and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {_rel(dest)}")
    assert not broken, f"{_rel(path)}: broken links:\n  " + "\n  ".join(broken)


def _missing_site_packages():
    missing = []
    for mod in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        try:
            found = importlib.util.find_spec(mod) is not None
        except ModuleNotFoundError:  # the parent package is missing
            found = False
        if not found:
            missing.append(mod)
    return missing


@pytest.mark.slow
def test_site_builds_strict(tmp_path):
    """``mkdocs build --strict``: every warning (a broken link or anchor, a page missing from the
    nav, a docstring mkdocstrings cannot parse) fails the build."""
    missing = _missing_site_packages()
    if missing:
        if IN_CI:
            pytest.fail(f"{', '.join(missing)} required in CI (the test extra of pyproject.toml installs them)")
        pytest.skip(f"{', '.join(missing)} not installed (pip install '.[test]')")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    site = tmp_path / "site"
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"), "-d", str(site)]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, f"mkdocs build --strict failed:\n{res.stdout[-4000:]}\n{res.stderr[-4000:]}"
    for page in PAGES:
        name = "index.html" if page.stem == "index" else f"{page.stem}/index.html"
        assert (site / name).is_file(), f"{name} not built"
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    assert 'class="doc doc-' in api, "the API page has no mkdocstrings output"
    # the docstrings' Sphinx roles became cross-references (docs/hooks/griffe_roles.py): none as raw text
    raw = re.findall(r":(?:func|meth|class|mod|attr|data|exc|obj|const):", api)
    assert not raw, f"{len(raw)} Sphinx roles rendered as text on the API page"
    assert api.count('class="autorefs autorefs-internal"') >= 10, "the API page's cross-references are gone"
    for result in ("designer.checks.CheckResult", "designer.verification.VerifyReport", "designer.tune.TuneResult",
                   "designer.analysis.core.AnalysisResult"):  # fmt: skip
        assert f'id="{result}"' in api, f"{result} has no reference entry"
