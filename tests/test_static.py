"""Static analysis of every generated C file (issue 6, item 4).

The corpus (tests/corpus.py): the committed examples under generated/ and one controller per law
(the NTSM+UDE with both estimators, FOSM, NTSMC, PID, FTSMC, CFTC), each with its generated
harness and -- where the spec has a [simulation] -- its closed-loop simulation file.

* gcc and clang at -O0, -O2, -O3 with the issue's flag set, as C99: no diagnostic at all;
* cppcheck --enable=all: no finding of severity error or warning (style findings are listed in
  docs/validation.md);
* cppcheck's MISRA C:2012 addon on each controller (<name>.c with its header): per rule, no more
  findings than docs/validation.md documents (MISRA below) -- a new kind of finding, or more of one,
  fails;
* Frama-C EVA on <name>_step through the generated driver (inputs over +-INPUT_MAX, states over
  +-state_max, the spec's parameters): no more alarms than documented (EVA_ALARMS, all zero),
  and a spec whose input bound allows overflow does raise alarms (the check can fail).
"""

import re
import subprocess
from collections import Counter

import pytest

from conftest import make_spec, need_tool, to_toml
from corpus import KEYS

WARN_FLAGS = ["-Wall", "-Wextra", "-Werror", "-pedantic", "-Wconversion", "-Wdouble-promotion", "-ffp-contract=off"]
OPTS = ["-O0", "-O2", "-O3"]

#: measured MISRA C:2012 findings per controller and rule (cppcheck 2.10 misra addon); docs/validation.md table
MISRA = {
    "custom_fosm": {"12.1": 2, "2.3": 1, "2.5": 4, "8.7": 1},
    "custom_ntsm_ude": {"12.1": 5, "2.3": 1, "2.5": 4, "21.15": 2, "8.7": 1},
    "paper_sim": {"12.1": 5, "2.3": 1, "2.5": 6, "21.15": 2, "8.7": 1},
    "pendulum": {"12.1": 7, "2.3": 1, "2.5": 6, "21.15": 2, "8.7": 1},
    "pneumatic_rig": {"12.1": 9, "2.3": 1, "2.5": 6, "8.7": 1},
    "super_twisting": {"12.1": 4, "2.3": 1, "2.5": 4, "8.7": 1},
    "law_ntsm_ude": {"12.1": 6, "2.3": 1, "2.5": 6, "21.15": 2, "8.7": 1},
    "law_ntsm_ude_classical": {"12.1": 5, "2.3": 1, "2.5": 6, "21.15": 2, "8.7": 1},
    "law_fosm": {"12.1": 2, "2.3": 1, "2.5": 4, "8.7": 1},
    "law_ntsmc": {"12.1": 3, "2.3": 1, "2.5": 4, "8.7": 1},
    "law_pid": {"12.1": 3, "2.3": 1, "2.5": 4, "8.7": 1},
    "law_ftsmc": {"12.1": 4, "2.3": 1, "2.5": 4, "8.7": 1},
    "law_cftc": {"12.1": 2, "2.3": 1, "2.5": 4, "8.7": 1},
}
#: Frama-C EVA alarms left per controller (docs/validation.md): none, except one where the lowering takes
#: both signed powers of e2 from one pow: |e2|/R with R = |e2|^d is bounded (by max(1, |e2|))
#: but EVA's non-relational intervals cannot see it (rig: d = 2/17; NTSMC, CFTC: d = beta - 1,
#: gamma - 1).  The cube-root family of the paper example needs no division.
EVA_ALARMS = {key: 0 for key in KEYS} | {"pneumatic_rig": 1, "law_ntsmc": 1, "law_cftc": 1}
EVA_PRECISION = "3"


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("key", KEYS)
def test_warnings_every_file(corpus, key, compiler, tmp_path):
    cc = need_tool(compiler)
    e = corpus(key)
    assert len(e.c_files) >= 2  # the controller and the harness at least
    for opt in OPTS:
        for src in e.c_files:
            res = _run([cc, "-x", "c", "-std=c99", *WARN_FLAGS, opt, f"-I{e.dir}", "-c", str(src),
                        "-o", str(tmp_path / "x.o")])  # fmt: skip
            assert res.returncode == 0 and not res.stderr.strip(), f"{compiler} {opt} {src.name}:\n{res.stderr}"


def _cppcheck(args, src, include):
    tool = need_tool("cppcheck")
    res = _run([tool, "--std=c99", "--suppress=missingIncludeSystem", f"-I{include}",
                "--template={severity}|{id}|{line}|{message}", *args, str(src)])  # fmt: skip
    found = [ln.split("|", 3) for ln in res.stderr.splitlines() if ln.count("|") >= 3]
    return res, found


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS)
def test_cppcheck_no_errors(corpus, key):
    e = corpus(key)
    for src in e.c_files:
        res, found = _cppcheck(["--enable=all", "--inline-suppr", "--error-exitcode=3"], src, e.dir)
        assert "Checking" in res.stdout, res.stdout + res.stderr  # it really ran
        bad = [f for f in found if f[0] in ("error", "warning")]
        assert not bad, f"{src.name}: {bad}"
        # what is left is style: the API functions are unused inside their own file, and the
        # fault guard's duplicate tests where a law has no sigma / no limits (docs/validation.md)
        assert {f[1] for f in found} <= {"unusedFunction", "knownConditionTrueFalse", "duplicateValueTernary"}, found


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS)
def test_misra_findings_documented(corpus, key):
    e = corpus(key)
    res, found = _cppcheck(["--addon=misra"], e.controller, e.dir)
    assert "Checking" in res.stdout and "Bailing out" not in res.stderr, res.stderr
    counts = Counter(re.sub(r"^misra-c2012-", "", f[1]) for f in found if f[1].startswith("misra"))
    other = [f for f in found if not f[1].startswith("misra")]
    assert not other, other
    # equal, not only at most: the table of docs/validation.md is what this run measures
    assert dict(counts) == MISRA[key], f"MISRA findings differ from docs/validation.md for {key}: {dict(counts)}"


def _eva(entry):
    tool = need_tool("frama-c")
    text = entry.controller.read_text()
    # the build probe's volatile NaN is an alarm to EVA (its semantics are IEEE, what the probe
    # checks): it uses the probe's ACSL contract; so it does the cube root's, whose bit-level body
    # is beyond EVA's domains
    specs = [f"{entry.name}_{fn}" for fn in ("nan_equal", "cbrt") if f"{entry.name}_{fn}(" in text]
    spec_of = ["-eva-use-spec", ",".join(specs)] if specs else []
    res = _run([tool, "-eva", "-eva-precision", EVA_PRECISION, *spec_of, str(entry.dir / f"{entry.name}_eva.c"),
                str(entry.controller)], cwd=entry.dir)  # fmt: skip
    out = res.stdout + res.stderr
    m = re.search(r"(\d+) alarms? generated by the analysis", out)
    assert res.returncode == 0 and m, out[-3000:]
    assert re.search(r"by the Eva analyzer:\s+0 errors", out), out[-3000:]
    return int(m.group(1)), out


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS)
def test_frama_c_eva_alarms(corpus, key):
    alarms, out = _eva(corpus(key))
    assert alarms <= EVA_ALARMS[key], out[-3000:]
    assert "Preconditions" in out and " 0 invalid" in out


def test_frama_c_eva_can_fail(tmp_path):
    """|inputs| <= 1e300 lets e1 = x - xd overflow: EVA must say so."""
    from corpus import Entry
    from designer.build import build
    from designer.codegen import Target
    from designer.codegen.c import BACKEND as C
    from designer.spec import parse_spec

    spec = parse_spec(to_toml(make_spec(**{"name": "wide", "limits": {"input_max": 1e300}})).encode())
    b = build(spec, run_check=False)
    for fname, text in {**b.files, **C.tool("eva", Target(b.ir, spec.meta))}.items():
        (tmp_path / fname).write_text(text)
    alarms, out = _eva(Entry("wide", "wide", tmp_path, spec))
    assert alarms > 0 and "non-finite" in out, out[-3000:]
