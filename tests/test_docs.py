"""The documentation (README.md and the mkdocs site under docs/).

* the site builds with ``mkdocs build --strict`` (every link and anchor between pages resolves,
  the API reference renders from the docstrings);
* README.md stays at most 10 KB (the rest lives in docs/);
* every full spec on the pages checks: a fenced block opened as ```` ```toml title="NAME.toml" ````
  is a complete spec a reader may save and run, so ``designer check`` must exit 0 on it
  (untitled toml blocks are fragments and are not run);
* every relative link of README.md and docs/*.md points to a file that exists (and, for a
  heading anchor in README.md, to a heading that exists).
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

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
    assert any(f == "docs/getting-started.md" for f, _ in names), names
    assert any(f == "README.md" for f, _ in names), names


@pytest.mark.slow
@pytest.mark.parametrize("where,name,text", [pytest.param(*b, id=f"{b[0]}:{b[1]}") for b in spec_blocks()])
def test_full_spec_checks(where, name, text, tmp_path, monkeypatch, capsys):
    """A spec the docs tell the reader to save passes ``designer check`` (exit 0)."""
    monkeypatch.chdir(tmp_path)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    code = main(["check", str(path)])
    out = capsys.readouterr()
    assert code == 0, f"{where}: {name}: designer check exit {code}\n{out.out[-3000:]}\n{out.err[-2000:]}"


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
