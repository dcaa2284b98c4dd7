"""No number in docs/ is written by hand from a run (issue 23, item 4).

tools/docs_numbers.py defines how a number is accounted for: cited from a file of docs/measured/
that tools/measure_docs.py (or the benchmark named in a generated block) writes, re-measured by a
test that reads it with ``docs_value``, or listed in docs/numbers.toml as an input stated in a
named file.  These tests hold the pages to it: every number is accounted for, every cited value
is the file's, every listed input is in its source, every re-measured number is read by a test.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import docs_numbers

TESTS = ROOT / "tests"


def test_every_number_is_accounted_for():
    loose = docs_numbers.unaccounted()
    assert not loose, f"{len(loose)} number(s) in docs/ that no measured file, test or ledger entry accounts for:\n" + "\n".join(loose[:60])


def test_every_cited_value_is_the_measured_files():
    stale = docs_numbers.stale_markers()
    assert not stale, "\n".join(stale)


def test_every_ledger_entry_is_on_its_page_and_in_its_source():
    problems = docs_numbers.ledger_problems()
    assert not problems, "\n".join(problems)


def test_every_re_measured_number_is_read_by_a_test():
    sources = "\n".join(p.read_text(encoding="utf-8") for p in TESTS.glob("test_*.py"))
    unread = [f"{page}: <!--t {key}-->" for key, page in docs_numbers.tested_keys().items()
              if not re.search(rf"docs_value\(\s*[\"']{re.escape(key)}[\"']", sources)]  # fmt: skip
    assert not unread, "numbers marked as re-measured that no test reads:\n" + "\n".join(unread)


# -- the mechanism itself, on pages made here ------------------------------------------------------

@pytest.fixture
def site(tmp_path, monkeypatch):
    docs = tmp_path / "docs"
    (docs / "measured").mkdir(parents=True)
    (docs / "measured" / "run.json").write_text(json.dumps({"laws": {"pid": {"l2": 0.042317}}, "runs": [1.5e-4, 2.0]}))
    monkeypatch.setattr(docs_numbers, "DOCS", docs)
    monkeypatch.setattr(docs_numbers, "MEASURED", docs / "measured")
    monkeypatch.setattr(docs_numbers, "LEDGER", docs / "numbers.toml")
    docs_numbers._measured.cache_clear()
    docs_numbers._ledger.cache_clear()
    yield docs
    docs_numbers._measured.cache_clear()
    docs_numbers._ledger.cache_clear()


@pytest.mark.parametrize("text,found", [
    ("PID reaches 0.042 here", ["0.042"]),
    ("a 2.7e-4 error, 3e5 samples", ["2.7e-4", "3e5"]),
    ("94 % of the draws, ×0.85 of the gain, 6.6× less", ["94", "0.85", "6.6"]),
    ("Section 5, eq. (11), 19 pass, issue 16, 2 cores", []),
    ("version v1.2.3 and file fig01_x.png", []),
])  # fmt: skip
def test_what_counts_as_a_number(text, found):
    assert docs_numbers.numbers_in(text) == found


def test_a_hand_written_number_is_found_and_a_cited_one_is_not(site):
    (site / "page.md").write_text("PID's l2 is <!--m run/laws/pid/l2 .3g-->0.0423<!--/m--> and FTSMC's 0.057.\n"
                                  "```toml\nrho = 150.5\n```\n`T = 0.01` is typed.\n")  # fmt: skip
    loose = docs_numbers.unaccounted()
    assert len(loose) == 1 and loose[0].startswith("page.md: 0.057"), loose


def test_a_stale_citation_is_found_and_rewritten(site):
    page = site / "page.md"
    page.write_text("l2 <!--m run/laws/pid/l2 .3g-->0.050<!--/m-->, <!--m run/runs/0 .2e-->x<!--/m--> and <!--m run/nope-->1<!--/m-->\n")
    stale = docs_numbers.stale_markers()
    assert len(stale) == 3 and "'0.0423'" in stale[0] and "no such measured value" in stale[2], stale
    page.write_text("l2 <!--m run/laws/pid/l2 .3g-->0.050<!--/m-->, <!--m run/runs/0 .2e-->x<!--/m--> and <!--m run/runs/1 %.0f-->1<!--/m--> %\n")
    assert docs_numbers.update() == 3
    assert page.read_text() == "l2 <!--m run/laws/pid/l2 .3g-->0.0423<!--/m-->, <!--m run/runs/0 .2e-->1.50e-4<!--/m--> and <!--m run/runs/1 %.0f-->200<!--/m--> %\n"
    assert docs_numbers.stale_markers() == []


def test_a_ledger_entry_must_hold(site, tmp_path):
    (site / "page.md").write_text("The paper's ρ = 150.5 and T = 0.01.\n")
    source = tmp_path / "spec.toml"
    source.write_text("rho = 150.5\n")
    (site / "numbers.toml").write_text(f'[[input]]\npage = "page.md"\ntext = "ρ = 150.5 and T = 0.01"\nsource = "{source}"\n')
    assert docs_numbers.unaccounted() == []
    problems = docs_numbers.ledger_problems()
    assert len(problems) == 1 and "0.01 not in" in problems[0], problems


def test_a_re_measured_number_reads_back(site):
    (site / "page.md").write_text("the overshoot is <!--t demo.overshoot-->0.326<!--/t--> here\n")
    assert docs_numbers.docs_value("demo.overshoot") == 0.326
    assert docs_numbers.tested_keys() == {"demo.overshoot": "page.md"}
    assert docs_numbers.unaccounted() == []


@pytest.mark.slow
def test_the_measuring_script_lists_its_measurements():
    """Every file a page cites is written by a measurement of tools/measurements/, and every file of
    docs/measured/ is a measurement's or a generated block's data: none is left from a run that no
    script repeats."""
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "measure_docs.py"), "--list"], capture_output=True, text=True,
                         timeout=300, check=False)  # fmt: skip
    assert res.returncode == 0, res.stderr
    names = {line.split()[0] for line in res.stdout.splitlines()}
    texts = [page.read_text(encoding="utf-8") for page in docs_numbers._pages()]
    cited = {m["ref"].split("/")[0] for text in texts for m in docs_numbers.MARK.finditer(text)}
    assert cited <= names, f"cited files no measurement of tools/measurements/ writes: {sorted(cited - names)}"
    blocks = {docs_numbers._block_renderer(m["script"], m["name"]) for text in texts for m in docs_numbers.BLOCK.finditer(text)}
    data = names | {found[0] for found in blocks if found is not None}
    orphans = sorted(p.stem for p in docs_numbers.MEASURED.glob("*.json") if p.stem not in data)
    assert not orphans, f"files of docs/measured/ no script writes: {orphans}"


def _cited(name: str) -> list[str]:
    """The paths into docs/measured/NAME.json that the pages cite."""
    return sorted({m["ref"] for page in docs_numbers._pages() for m in docs_numbers.MARK.finditer(page.read_text(encoding="utf-8"))
                   if m["ref"].split("/")[0] == name})  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_sim_comparison", "getting_started_msd"])
def test_a_measurement_run_again_gives_the_cited_values(name, tmp_path):
    """The cheap measurements, run again here: every value a page cites from them comes out the
    same (to 1e-9 relative: the loops are deterministic C), so their files are not stale."""
    res = subprocess.run([sys.executable, str(ROOT / "tools" / "measure_docs.py"), name, "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=600, check=False)  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    fresh = json.loads((tmp_path / f"{name}.json").read_text(encoding="utf-8"))
    refs = _cited(name)
    assert refs, f"no page cites {name}"
    for ref in refs:
        value = fresh
        for key in ref.split("/")[1:]:
            value = value[int(key)] if isinstance(value, list) else value[key]
        assert value == pytest.approx(docs_numbers.lookup(ref), rel=1e-9, abs=1e-300), ref
