"""Where every number of docs/ comes from, and the one command that refreshes them.

A number on a page is accounted for in exactly one of these ways:

* **measured, from a file a script regenerates** -- written inline as
  ``<!--m NAME/key/key FMT-->0.122<!--/m-->``: the value at that path of
  ``docs/measured/NAME.json`` (list items by index; a key with a dot is one key), formatted with
  FMT (a Python format spec, ``.4g`` when absent; a leading ``%`` scales by 100 first, for a
  percentage; a trailing ``e`` spec prints the exponent without its padding zero, ``2.7e-4``).
  ``tools/measure_docs.py`` writes the files and rewrites the text between the markers;
* **measured, in a generated block** -- ``<!-- NAME: begin (SCRIPT writes this block) -->`` ...
  ``<!-- NAME: end -->``, the block SCRIPT renders from ``docs/measured/NAME.json``
  (its ``render(doc)``, or ``RENDER[NAME](doc)`` for a script that writes several blocks);
* **re-measured by a test** -- ``<!--t KEY-->0.24<!--/t-->``: a test reads the stated value with
  :func:`docs_value` and measures it again within its stated tolerance (a key no test reads is an
  unaccounted number);
* **not measured**: an input (a spec's value, the paper's, a default, a standard's version),
  listed in ``docs/numbers.toml`` with the snippet of the page it stands in and the file it is
  stated in -- every number of the snippet must occur in that file (``PAGE#NAME.toml``: in the full
  spec a page gives under that title).

Fenced code blocks are code a reader types (specs, Python, shell), and the transcripts of a run
(``text`` blocks) are compared with the run by tests/test_docs.py; docs/contract.md is the
integration contract, whose numbers are definitions.  What counts as a number: a decimal
(``0.122``, ``1.5e-3``, ``2e-4``), and any figure followed by ``%`` or ``×`` or written right after
``×`` (a factor, ``×0.85``; "RK4 × 2", with its space, is a count) -- a count or an equation's
number is no measurement.

``python tools/docs_numbers.py`` lists the unaccounted numbers and the stale markers (exit 1 when
there is one); ``--update`` rewrites the markers' text from the files.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import sys
import tomllib
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
MEASURED = DOCS / "measured"
LEDGER = DOCS / "numbers.toml"
#: further ledgers beside it (docs/numbers.*.toml), read as parts of the same list
LEDGER_PARTS = "numbers.*.toml"
#: the paper's text, beside the repository (absent on a clone of its own: its snippets are then only found on the page)
PAPER = ROOT.parent / "shared" / "000_25d145f060b807ca.txt"
#: pages whose numbers are definitions, not measurements
NORMATIVE = ("contract.md",)

MARK = re.compile(r"<!--m (?P<ref>[^\s>]+)(?: (?P<fmt>[^\s>]+))?-->(?P<text>.*?)<!--/m-->")
TESTED = re.compile(r"<!--t (?P<key>[\w.:-]+)-->(?P<text>.*?)<!--/t-->")
BLOCK = re.compile(r"<!-- (?P<name>[\w-]+): begin \((?P<script>\S+) writes this block\) -->\n?(?P<body>.*?)\n?<!-- (?P=name): end -->",
                   re.DOTALL)  # fmt: skip
FENCE = re.compile(r"^(?P<ind>[ \t]*)(?P<fence>```+|~~~+)(?P<info>[^\n]*)\n(?P<body>.*?)^(?P=ind)(?P=fence)[ \t]*$",
                   re.MULTILINE | re.DOTALL)  # fmt: skip
CODE_SPAN = re.compile(r"(`+).+?\1", re.DOTALL)
COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
LINK_TARGET = re.compile(r"\]\([^)]*\)")
#: a number: a decimal or exponent form, or any figure with a percent or times sign beside it
NUMBER = re.compile(r"(?<![\w.])(?:\d+\.\d+(?:e[-+−]?\d+)?|\d+e[-+−]?\d+)(?![\w.]*\d)"
                    r"|(?<![\w.])\d+(?:\.\d+)?(?=\s?[%×])|(?<=×)\d+(?:\.\d+)?", re.IGNORECASE)  # fmt: skip

__all__ = ["docs_value", "formatted", "lookup", "numbers_in", "stale_markers", "unaccounted", "update"]


def lookup(ref: str):
    """The value a marker's ``NAME/key/...`` names in docs/measured/NAME.json."""
    name, *path = ref.split("/")
    value = _measured(name)
    for key in path:
        value = value[int(key)] if isinstance(value, list) else value[key]
    return value


@cache
def _measured(name: str):
    return json.loads((MEASURED / f"{name}.json").read_text(encoding="utf-8"))


def formatted(value, fmt: str | None = None, missing: str = "-") -> str:
    """A measured value as a page prints it (see the module's docstring for FMT); ``None`` (not
    measured) as ``missing``.  The one rule of the pages and of the measurements' tables."""
    if isinstance(value, str):
        return value
    if value is None:
        return missing
    fmt = fmt or ".4g"
    if fmt.startswith("%"):
        value, fmt = value * 100, fmt[1:] or ".3g"
    text = format(value, fmt)
    return re.sub(r"e([-+])0*(\d)", lambda m: "e" + ("-" if m[1] == "-" else "") + m[2], text)


def _pages():
    return sorted(p for p in DOCS.glob("*.md") if p.name not in NORMATIVE)


def stale_markers() -> list[str]:
    """Every ``m`` marker whose text is not its file's value, every block its script would write otherwise."""
    out = []
    for page in _pages():
        text = page.read_text(encoding="utf-8")
        for lineno, line in enumerate(text.splitlines(), 1):
            if re.match(r"[ \t]*<!--[mt] ", line):  # markdown would make it an HTML block, not a word of the paragraph
                out.append(f"{page.name}:{lineno}: a line starts with a marker (keep it inside the sentence's line)")
        for m in MARK.finditer(text):
            try:
                want = formatted(lookup(m["ref"]), m["fmt"])
            except (OSError, KeyError, IndexError, ValueError, TypeError) as exc:
                out.append(f"{page.name}: <!--m {m['ref']}-->: no such measured value ({type(exc).__name__}: {exc})")
                continue
            if m["text"] != want:
                out.append(f"{page.name}: <!--m {m['ref']}--> says {m['text']!r}, docs/measured has {want!r}")
        for m in BLOCK.finditer(text):
            want = _rendered_block(m["script"], m["name"])
            if want is None:
                out.append(f"{page.name}: block {m['name']}: no docs/measured/{m['name']}.json or no render() in {m['script']}")
            elif m["body"].strip() != want.strip():
                out.append(f"{page.name}: block {m['name']} differs from what {m['script']} renders from docs/measured/{m['name']}.json")
    return out


def _block_renderer(script: str, name: str):
    """``(DATA, function)`` for block NAME of SCRIPT: ``RENDER[NAME]`` -- a function of
    docs/measured/NAME.json, or ``(DATA, function)`` of docs/measured/DATA.json, or ``(None,
    function)`` of nothing (a table of the tool's own, its inputs) -- or its ``render``; None when
    SCRIPT has neither."""
    path = ROOT / script
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(f"_docs_block_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.path[:0] = [str(path.parent), str(ROOT / "tools")]  # its siblings, and this module for its formatter
    try:
        spec.loader.exec_module(module)
    finally:
        del sys.path[:2]
    render = getattr(module, "RENDER", {}).get(name) or getattr(module, "render", None)
    if render is None:
        return None
    return render if isinstance(render, tuple) else (name, render)


def _rendered_block(script: str, name: str) -> str | None:
    """What SCRIPT renders for block NAME (:func:`_block_renderer`); None without its file."""
    found = _block_renderer(script, name)
    if found is None:
        return None
    data, render = found
    if data is None:  # rendered from the tool's own tables, no run
        return render()
    source = MEASURED / f"{data}.json"
    return render(json.loads(source.read_text(encoding="utf-8"))) if source.is_file() else None


def update(names=None, pages=None) -> int:
    """Rewrite the ``m`` markers' text and the generated blocks from their files (only those citing
    the measurements ``names``, only on ``pages``, when given); the number changed.  A marker whose
    file or value is missing is left as it is (:func:`stale_markers` reports it)."""
    changed = 0
    for page in _pages():
        if pages is not None and page.name not in pages:
            continue
        text = page.read_text(encoding="utf-8")

        def fill(m):
            nonlocal changed
            if names is not None and m["ref"].split("/")[0] not in names:
                return m[0]
            try:
                new = formatted(lookup(m["ref"]), m["fmt"])
            except (OSError, KeyError, IndexError, ValueError, TypeError):
                return m[0]
            changed += new != m["text"]
            return m[0].replace(f"-->{m['text']}<!--/m-->", f"-->{new}<!--/m-->")

        def block(m):
            nonlocal changed
            if names is not None:
                found = _block_renderer(m["script"], m["name"])
                if found is None or found[0] not in names:
                    return m[0]
            body = _rendered_block(m["script"], m["name"])
            if body is None or body.strip() == m["body"].strip():
                return m[0]
            changed += 1
            line_start = m.string.rfind("\n", 0, m.start()) + 1  # the block's indentation (a list item's)
            indent = re.match(r"[ \t]*", m.string[line_start : m.start()])[0]
            return f"<!-- {m['name']}: begin ({m['script']} writes this block) -->\n{body}\n{indent}<!-- {m['name']}: end -->"

        new = BLOCK.sub(block, MARK.sub(fill, text))
        if new != text:
            page.write_text(new, encoding="utf-8")
    return changed


def docs_value(key: str) -> float:
    """The number a page states inside ``<!--t KEY-->...<!--/t-->`` (for the test that re-measures it)."""
    found = [m["text"] for page in _pages() for m in TESTED.finditer(page.read_text(encoding="utf-8")) if m["key"] == key]
    if len(found) != 1:
        raise KeyError(f"<!--t {key}--> occurs {len(found)} times in docs/ (once expected)")
    return float(found[0].replace("−", "-"))


def _prose(text: str) -> str:
    """What is left to account for: the page without code, comments, link targets and markers' numbers."""
    text = BLOCK.sub("", text)
    text = MARK.sub("", text)
    text = TESTED.sub("", text)
    text = FENCE.sub("", text)
    text = COMMENT.sub("", text)
    text = CODE_SPAN.sub("", text)
    return LINK_TARGET.sub("]", text)


def numbers_in(text: str) -> list[str]:
    return [m.group(0).strip() for m in NUMBER.finditer(text)]


@cache
def _ledger():
    files = ([LEDGER] if LEDGER.is_file() else []) + sorted(LEDGER.parent.glob(LEDGER_PARTS))
    return [entry for f in files for entry in tomllib.loads(f.read_text(encoding="utf-8")).get("input", [])]


def _source_text(source: str) -> str | None:
    """The text an input is stated in: a file, the paper, or ``PAGE#NAME.toml``, a full spec of a page."""
    if "#" in source:
        path, title = source.split("#", 1)
        for m in FENCE.finditer((ROOT / path).read_text(encoding="utf-8")):
            if re.search(rf'\btitle="{re.escape(title)}"', m["info"]):
                return m["body"]
        return ""
    if source == "paper":
        return PAPER.read_text(encoding="utf-8", errors="replace") if PAPER.is_file() else None
    path = ROOT / source
    return path.read_text(encoding="utf-8") if path.is_file() else ""


def _value(text: str) -> float:
    """A number as written (``1_000_000``, ``1e6``, ``2.7e−4``) as a float, to compare spellings."""
    return float(text.replace("_", "").replace("−", "-"))


def ledger_problems() -> list[str]:
    """Ledger entries whose snippet is not on its page, or whose numbers are not in their source."""
    out = []
    for entry in _ledger():
        page, snippet, source = entry["page"], entry["text"], entry["source"]
        if snippet not in (DOCS / page).read_text(encoding="utf-8"):
            out.append(f"docs/numbers.toml: {page}: {snippet!r} is not on the page")
            continue
        src = _source_text(source)
        if src is None:
            continue
        stated = {_value(n) for n in re.findall(r"(?<![\w.])\d[\d_]*(?:\.\d+)?(?:e[-+−]?\d+)?", src, re.IGNORECASE)}
        missing = [n for n in numbers_in(snippet) if _value(n) not in stated]
        if missing:
            out.append(f"docs/numbers.toml: {page}: {snippet!r}: {', '.join(missing)} not in {source}")
    return out


def unaccounted() -> list[str]:
    """``page: line: number`` for each number no marker, block, test or ledger entry accounts for."""
    out = []
    for page in _pages():
        text = page.read_text(encoding="utf-8")
        for snippet in (e["text"] for e in _ledger() if e["page"] == page.name):
            text = text.replace(snippet, "")
        for line in _prose(text).splitlines():
            for n in numbers_in(line):
                out.append(f"{page.name}: {n}   in: {line.strip()[:110]}")
    return out


def tested_keys() -> dict[str, str]:
    """KEY -> page for every ``t`` marker."""
    return {m["key"]: page.name for page in _pages() for m in TESTED.finditer(page.read_text(encoding="utf-8"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--update", action="store_true", help="rewrite the markers' text from docs/measured/")
    ap.add_argument("--page", action="append", help="only this page (docs/NAME.md's NAME.md; repeatable)")
    args = ap.parse_args(argv)
    if args.update:
        print(f"{update(pages=args.page)} marker(s) rewritten")
    problems = stale_markers() + ledger_problems()
    loose = unaccounted()
    for line in problems + loose:
        print(line)
    print(f"{len(loose)} unaccounted number(s), {len(problems)} stale marker(s) or ledger entries")
    return 1 if problems or loose else 0


if __name__ == "__main__":
    raise SystemExit(main())
