"""What the terminal shows (issue 24, items 2 and 5): one line of at most 100 characters per check,
the whole evidence with --verbose; spec errors that point at the typo; a missing file said so."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import EXAMPLE_CHECKS, EXAMPLES, example_check_json
from designer.checks.results import LINE_WIDTH, CheckResult, check_line, shortened
from designer.cli import main


@EXAMPLE_CHECKS
@pytest.mark.slow
def test_check_prints_one_short_line_per_check_and_verbose_the_whole_evidence(capsys):
    doc = example_check_json("paper_sim")  # measured once per run; the CLI reads it from the cache
    assert main(["check", str(EXAMPLES / "paper_sim.toml")]) == 0
    brief = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in brief) <= LINE_WIDTH, max(brief, key=len)
    assert main(["check", str(EXAMPLES / "paper_sim.toml"), "--verbose"]) == 0
    verbose = capsys.readouterr().out.splitlines()
    # --verbose: each check's line holds its whole message, as the JSON has it
    def by_id(lines):
        return {m[1]: ln for ln in lines if (m := re.match(r"  \S+ +\S+ +\((\S+)\) ", ln))}

    brief_lines, verbose_lines = by_id(brief), by_id(verbose)
    assert list(brief_lines) == list(verbose_lines) == [c["id"] for c in doc["checks"]]
    for c in doc["checks"]:
        assert verbose_lines[c["id"]].endswith(f"{c['title']}: {c['message']}"), c["id"]
        assert brief_lines[c["id"]].split()[:2] == [c["severity"], c["status"]]
    assert len(brief) == len(verbose) + 1  # the note on how to see the rest
    # the headlines state the deciding numbers the evidence holds
    est = next(c for c in doc["checks"] if c["id"] == "est")
    ratio = float(re.search(r"ratio (\S+) <", brief_lines["est"])[1])
    assert ratio == pytest.approx(est["data"]["worst_relative_error"], rel=1e-3)
    lsim = next(c for c in doc["checks"] if c["id"] == "l.sim")
    assert f"{len(lsim['data']['worlds'])}/{len(lsim['data']['worlds'])} worlds hold" in brief_lines["l.sim"]


_TEXT = st.text(alphabet=st.sampled_from(list("ab1 ,;:()[]=|<.")), min_size=0, max_size=300)


@given(_TEXT, st.integers(min_value=10, max_value=120))
def test_a_shortened_message_is_a_prefix_of_whole_statements(text, width):
    """Never a rewording: the shortened text is the message's own start; it fits; a cut never
    falls inside brackets (half of "(1, 0)" would state another pair)."""
    out = shortened(text, width)
    assert len(out) <= width or out == text[:len(out)]
    if out == text:
        return
    assert out.endswith(" ...")
    head = out[: -len(" ...")]
    assert text.startswith(head)
    assert len(out) <= width


def test_the_cut_keeps_bracketed_values_whole():
    text = "closed loop, measured: holds in all 3 worlds; e(0) = (1, 0): converged, |e1| <= 9.3e-08; e(0) = (-0.1, 0)"
    for width in range(30, len(text)):
        out = shortened(text, width)
        head = out[: -len(" ...")] if out.endswith(" ...") else out
        assert head.count("(") == head.count(")"), (width, out)
        assert not re.search(r"= $|<= ?$", head), (width, out)


def test_a_headline_replaces_the_message_only_when_the_line_is_too_long():
    r = CheckResult("m", "stability margins", "pass", "measured: " + "x" * 200, status="measured",
                    headline="gain x0.5: holds, gain x2: holds")
    assert check_line(r).endswith("stability margins: gain x0.5: holds, gain x2: holds")
    assert check_line(r, width=None).endswith("x" * 200)
    short = CheckResult("a", "t", "pass", "fits", status="proven", headline="never shown")
    assert check_line(short).endswith("t: fits")


@pytest.mark.parametrize("change,unknown,meant", [
    (("\nrho = ", "\nrh0 = "), "controller.rh0", "rho"),
    (("\nsample_time = ", "\nsampletime = "), "sampletime", "sample_time"),
    (("\nT = ", "\nt = "), "controller.filter.t", "T"),
])  # fmt: skip
def test_a_misspelt_required_key_is_named_with_the_key_it_misspells(change, unknown, meant, tmp_path, capsys):
    text = (EXAMPLES / "paper_sim.toml").read_text(encoding="utf-8")
    assert change[0] in text
    path = tmp_path / "typo.toml"
    path.write_text(text.replace(change[0], change[1], 1), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err  # the missing key is the typo's symptom: not reported again
    assert err.startswith(f"designer: invalid spec: {unknown}: unknown key; did you mean '{meant}'?"), err


def test_an_unread_key_that_is_no_typo_is_not_suggested(tmp_path, capsys):
    text = (EXAMPLES / "paper_sim.toml").read_text(encoding="utf-8")
    path = tmp_path / "missing.toml"
    path.write_text(re.sub(r"\nrho = [^\n]*", "\n", text, count=1), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    assert capsys.readouterr().err == "designer: invalid spec: controller.rho: required key is missing\n"


def test_a_missing_spec_file_is_no_such_file(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert capsys.readouterr().err == f"designer: no such file: {str(tmp_path / 'nope.toml')!r}\n"
    assert main(["check", str(tmp_path)]) == 2
    assert "it is a directory" in capsys.readouterr().err


@pytest.mark.parametrize("key,text,where", [
    ("disturbance", "step(t - 1)", "simulation.reference"),  # a set-point change belongs to the reference
    ("disturbance", "sig(t, 2)", "a custom law's signals"),
])  # fmt: skip
def test_a_refused_function_says_where_it_is_allowed(key, text, where, tmp_path, capsys):
    spec = (EXAMPLES / "paper_sim.toml").read_text(encoding="utf-8")
    line = next(ln for ln in spec.splitlines() if ln.startswith(f"{key} = "))
    path = tmp_path / "f.toml"
    path.write_text(spec.replace(line, f'{key} = "{text}"'), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"simulation.{key}: call of" in err and f"is allowed in {where}" in err, err


@pytest.mark.slow
def test_every_command_keeps_its_text_to_100_columns(tmp_path, capsys):
    """simulate, claims, generate, verify and analyze on a small design: no output line longer than
    100 characters (the long ones are wrapped: the text is all there)."""
    from conftest import make_spec, to_toml

    doc = make_spec(**{"check.duration": 1.0})
    doc["simulation"] = {"duration": 2.0, "x0": 0.2, "reference": "sin(t)", "disturbance": "0.2*sin(3*t)"}
    path = tmp_path / "small.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    for argv in (["simulate", str(path), "--compare", "all", "--out", str(tmp_path / "s")], ["claims", str(path)],
                 ["generate", str(path), "--out", str(tmp_path / "g")], ["verify", str(tmp_path / "g")],
                 ["analyze", str(path), "--out", str(tmp_path / "a")]):  # fmt: skip
        assert main(argv) == 0, argv
        out = capsys.readouterr()
        lines = (out.out + out.err).splitlines()
        # a line may pass 100 only as one token too long to break (a long temporary path)
        long = [ln for ln in lines if len(ln) > LINE_WIDTH and len(ln.split()) > 1]
        assert lines and not long, (argv[0], long)


def test_wrapping_keeps_every_word():
    from designer.util.terminal import wrapped

    text = "  evidence: " + " ".join(f"w{i}" for i in range(80)) + "\nshort"
    out = wrapped(text, 40)
    assert out.split() == text.split() and max(len(ln) for ln in out.splitlines()) <= 40
    assert out.splitlines()[1].startswith("      w")  # the continuation indented under its line
