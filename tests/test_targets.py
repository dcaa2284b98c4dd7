"""Processor in the loop, emulated, and the sanitizer run (issue 6, items 4 and 5).

``designer verify DIR --target ppc|armhf`` cross-compiles the controller with the generated
harness and runs it under qemu-user; ``--target sanitize`` builds it natively with
ASan + UBSan.  Both go through designer.verify's sequences, reference, model and bounds.
"""

import json

import pytest

from conftest import EXAMPLES, need_tool
from corpus import EXAMPLE_NAMES, KEYS
from designer.verification import targets
from designer.cli import main
from designer.codegen.c import CPrinter
from designer.errors import DesignerError
from designer.build import build
from designer.util.files import write_files
from designer.spec import load_spec
from designer.verification import REL_BOUND, verify

TOOLS = {"ppc": ("powerpc-linux-gnu-gcc", "qemu-ppc"), "armhf": ("arm-linux-gnueabihf-gcc", "qemu-arm")}


def _need(target):
    for tool in TOOLS[target]:
        need_tool(tool)


#: (key, target) -> the criterion verify fails on, and why (docs/validation.md); "*": every target.
#: Strict: when one of these starts to pass, the test fails until the entry and its mention in docs/validation.md go.
KNOWN_FAIL = {
}


def _check(rep, key, target):
    known = KNOWN_FAIL.get((key, target)) or KNOWN_FAIL.get((key, "*"))
    if known is None:
        assert rep.ok, rep.format()
        return
    assert not rep.ok, f"{key} on {target} passes now: drop it from KNOWN_FAIL and docs/validation.md\n" + rep.format()
    assert not rep.nonfinite and not rep.mismatched_nonfinite, rep.format()
    if known == "c_vs_model":
        assert rep.max_cpy_rel <= (REL_BOUND if target != "armhf" else 1e-11), rep.format()
        assert REL_BOUND < rep.max_cmodel_rel < 1e-11, rep.format()
    else:
        assert rep.max_cmodel_rel <= REL_BOUND and REL_BOUND < rep.max_cpy_rel < 1e-10, rep.format()
        assert max(r.cpy_rel_norm for r in rep.rows) <= 1e-15, rep.format()  # ulps of the signal's scale


@pytest.mark.slow
@pytest.mark.parametrize("target", ["ppc", "armhf"])
@pytest.mark.parametrize("key", KEYS)
def test_pil_agrees(corpus, key, target):
    _need(target)
    rep = verify(corpus(key).dir, target=target)
    assert rep.target == target and set(rep.sequences) == {"closed_loop", "random", "edge_e2", "faults", "states"}
    assert rep.samples > 20000
    _check(rep, key, target)
    if target == "ppc":  # the same libm algorithms as the host's: bit-identical with the Python reference
        assert rep.max_cpy_rel == 0.0, rep.format()


@pytest.mark.slow
@pytest.mark.parametrize("key", KEYS)
def test_sanitizers_over_verify_sequences(corpus, key):
    """ASan + UBSan over the verify sequences: any finding aborts the harness and raises."""
    need_tool("gcc")
    rep = verify(corpus(key).dir, target="sanitize")
    assert rep.max_cpy_rel == 0.0, rep.format()  # same machine, same libm: bit-identical
    _check(rep, key, "sanitize")


def test_sanitizer_finding_fails(corpus, monkeypatch):
    """An out-of-bounds read in the harness must stop the run and fail it."""
    need_tool("gcc")
    e = corpus(EXAMPLE_NAMES[0])
    orig = targets.harness_source

    def oob(ir, meta):
        files = orig(ir, meta)
        call = f"{ir.name}_step(&state, &params, &in, &out);"
        bad = "{ int probe[2] = {0, 0}; volatile int k = 2; in.ude_enable = probe[k]; } " + call
        return {n: t.replace(call, bad) for n, t in files.items()}

    monkeypatch.setattr(targets, "harness_source", oob)
    with pytest.raises(DesignerError, match="runtime error|AddressSanitizer"):
        verify(e.dir, target="sanitize")


@pytest.mark.slow
def test_pil_catches_a_c_printer_bug(tmp_path, monkeypatch):
    """A wrong constant in the C only: the emulated target disagrees with the Python reference."""
    _need("ppc")
    orig = CPrinter.literal
    monkeypatch.setattr(CPrinter, "literal", lambda self, v: orig(self, v * (1 + 1e-10) if v == 3.0 else v))
    out = write_files(build(load_spec(EXAMPLES / "paper_sim.toml")).files, tmp_path / "g")
    rep = verify(out, target="ppc")
    assert rep.max_cpy_rel > REL_BOUND and not rep.ok


@pytest.mark.slow
def test_cli_target_json(capsys):
    _need("armhf")
    from conftest import ROOT

    assert main(["verify", str(ROOT / "generated" / "paper_sim"), "--target", "armhf", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] and doc["target"] == "armhf" and "qemu-arm" in doc["compiler"]
    assert set(doc["outputs"]) >= {"u", "sigma", "w_hat", "fault"}


def test_missing_cross_compiler_is_one_line(corpus, monkeypatch, capsys):
    monkeypatch.setitem(targets.TARGETS, "ppc", targets.Target("ppc", "x", "no-such-gcc-xyz", "qemu-ppc", "/nonexistent"))
    assert main(["verify", str(corpus(EXAMPLE_NAMES[0]).dir), "--target", "ppc"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no-such-gcc-xyz not found" in err


def test_harness_protocol(corpus, tmp_path):
    """R resets, S steps, a malformed line is answered with E <line> and status 2; hex floats
    round-trip exactly (including -0, subnormals and inf)."""
    import subprocess

    from designer.verification import load_generated

    need_tool("gcc")
    e = corpus("paper_sim")
    run, _ = targets.build_harness(load_generated(e.dir), targets.Target("host", "host", None, None, None), tmp_path)
    text = "S 0x1p-1 -0x0p+0 0 0 0 1\nS 0.5 0 0 0 0 1\nR\nS 0x1p-1 -0x0p+0 0 0 0 1\nS inf 0 0 0 0 1\nS 1 2\n"
    res = subprocess.run(run, input=text, capture_output=True, text=True)
    lines = res.stdout.splitlines()
    assert res.returncode == 2 and lines[-1] == "E 6", res.stdout
    assert lines[0] == lines[2] != lines[1]  # R: the same answer as from the initial state
    assert lines[3].split()[-1] == "1"  # a non-finite input: fault 1


@pytest.mark.slow
def test_ppc_fused_multiply_add_is_refused_by_the_source(monkeypatch):
    """With contraction PowerPC gcc fuses a*b + c into fmadd (one rounding instead of two) and
    the C no longer performs the Python reference's operations (before issue 13 this build was
    off by more than 1e-12 of the terms' magnitude).  The generated source now turns contraction
    off itself (#pragma GCC optimize): built with -ffp-contract=fast it stays bit-identical."""
    _need("ppc")
    from conftest import ROOT

    flags = tuple("-ffp-contract=fast" if f == "-ffp-contract=off" else f for f in targets.HARNESS_CFLAGS)
    assert "-ffp-contract=fast" in flags
    monkeypatch.setattr(targets, "HARNESS_CFLAGS", flags)
    rep = verify(ROOT / "generated" / "pneumatic_rig", target="ppc")
    assert rep.max_cpy_rel == 0.0 and rep.ok, rep.format()
