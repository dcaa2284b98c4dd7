"""Hardening, round two (issue 13), through the command line: classes 1, 2, 3, 11 and the CLI part
of 12.

1. No internal error: a corpus of specs at and beyond every documented limit -- non-integer
   constants as g for every law, f = x/0 and relatives, gains, parameters and Ts at the limits and
   just beyond, every catalogue function at edge arguments, odd scenarios, float32 -- is checked
   (exit 0 or 1) or refused naming the key (exit 2, one line), never exit 3 or a traceback.
2. Bounded cost: inputs that hung, or took gigabytes, run under an address-space limit and a
   wall-clock timeout in a subprocess, and those refused are refused in seconds; no file input
   (a device, a FIFO, a directory, a huge file, standard input) blocks or reads without bound.
3. Dead controllers: g vanishing (or f, g undefined) at the nominal parameter values is exit 2;
   anywhere in the operating range a check error (exit 1) and generate writes nothing.
11. The output directory: staging inside DIR, stale staging of a killed writer removed, an empty
   ``--out`` and a dangling symbolic link refused, a read-only parent and a mount point work,
   the umask is respected.
12. Messages: a key given twice is named; ``-`` is standard input for check, generate, simulate.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import re
import resource
import shutil
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import EXAMPLES, ROOT, make_spec, to_toml

from designer.cli import main
from designer.laws import LAWS
from designer.laws.base import GAIN_MAX, GAIN_MIN
from designer.spec import MAX_SPEC_BYTES
from designer.spec.custom import MAX_INLINED_NODES
from designer.spec.expressions import MAX_CONST_MAGNITUDE, MIN_CONST_MAGNITUDE
from designer.spec.load import MAX_PLANT_PARAMS, MIN_SAMPLE_TIME
from designer.symbolic import catalogue
from designer.util.files import STAGE_PREFIX

#: runs whole commands, subprocesses under resource limits: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

PAPER = EXAMPLES / "paper_sim.toml"
#: the top-level tables and keys a spec error may name (the first part of its dotted key)
TOP_KEYS = {"spec", "name", "sample_time", "precision", "plant", "controller", "actuator", "check", "limits",
            "differentiator", "io", "simulation", "analysis", "requirements", "export", "uncertainty", "units"}
SPEC_LINE = re.compile(r"designer: invalid spec: ([^:\s]+): \S.*")
SUMMARY = re.compile(r"^  \d+ pass, \d+ warning, \d+ error \(", re.MULTILINE)

CUSTOM = {"law": "custom", "gains": {"rho": 2.0, "beta": 1.0},
          "signals": {"sigma": "e1 + e2", "tau": "-beta*e2 - rho*sign(sigma)"}}  # fmt: skip


def controller(law: str, **changes) -> dict:
    """The controller table of ``law`` with its default gains (the custom law: FOSM in the spec)."""
    ctl = copy.deepcopy(CUSTOM) if law == "custom" else {"law": law, **copy.deepcopy(LAWS[law].defaults)}
    ctl.update(changes)
    return ctl


def spec(**changes) -> dict:
    """The tests' base spec (ntsm_ude, f = 0, g = 1) with a short [check] run."""
    changes.setdefault("check", {"duration": 1.0})
    return make_spec(**changes)


def fast_spec(**changes) -> dict:
    """A spec whose check takes a fraction of a second (FOSM): for the output-directory tests."""
    return spec(controller=controller("fosm"), **changes)


def short_paper(duration: float = 1.0) -> str:
    """The paper example with a shorter scenario."""
    text = PAPER.read_text()
    assert "duration = 20.0" in text
    return text.replace("duration = 20.0", f"duration = {duration!r}", 1)


def run_main(argv, capsys) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_spec_error(err: str, key: str | None = None) -> str:
    """``err`` is exactly one line ``designer: invalid spec: <key>: ...``; returns the key."""
    lines = err.split("\n")
    assert len(lines) == 2 and lines[1] == "", f"not one line: {err!r}"
    m = SPEC_LINE.fullmatch(lines[0])
    assert m, err
    assert m.group(1).split(".")[0].split("[")[0] in TOP_KEYS, err
    if key is not None:
        assert m.group(1) == key, err
    return m.group(1)


def assert_no_internal_error(rc: int, out: str, err: str) -> None:
    assert rc in (0, 1, 2), (rc, err)
    assert "Traceback" not in err and "Traceback" not in out, err
    assert "internal error" not in err, err


# --------------------------------------------------------------------------------------------
# class 1: the corpus
# --------------------------------------------------------------------------------------------

CHECKED = "checked"  # exit 0 or 1: the design was checked (a clean verdict, whatever it is)
ERROR = "error"  # exit 1: a check found an error


def beyond_input_max(*keys: str) -> tuple[str, ...]:
    """Exit 2 with one line per key, in order, each naming its key and refusing a value beyond
    ``[limits] input_max``: a run the controller would fault on at every such sample (it
    computes no u), refused at load (designer/spec/load.py, _within_input_max)."""
    return keys


def _corpus() -> list[tuple[str, object, str]]:
    """``(id, spec document or TOML text, expectation)``: CHECKED, ERROR, or the key an exit 2
    must name."""
    rows = []

    def add(rid, doc, expect=CHECKED):
        rows.append((rid, doc, expect))

    # non-integer float constants as g, for every law (g = "0.5" ended in a PolyElement TypeError)
    for law in LAWS:
        for g in ("0.5", "1.5e-3", "2/3"):
            add(f"g={g}-{law}", spec(controller=controller(law), **{"plant.g": g}))
    add("g=-0.25-ntsm_ude", spec(**{"plant.g": "-0.25"}))
    add("g=pi/7-ntsm_ude", spec(**{"plant.g": "pi/7"}))
    # f = x/0 and its relatives: refused before sympy folds them to zoo; or a check error where
    # the pole depends on x
    for f in ("x/0", "x/0.0", "x/(1 - 1)", "0/0", "x/(x - x)", "x/(2**-64 - 2**-64)", "x*0**-1", "y/(a - a)",
              "x/(pi - pi)", "x/(1e-300*1e-300)"):  # fmt: skip
        add(f"f={f}", spec(**{"plant.f": f, "plant.params": {"a": 1.0}}), "plant.f")
    for f in ("1/x", "x/y", "1/(x - 3.5)", "log(x)", "sqrt(x)", "tan(x)"):
        add(f"f={f}", spec(**{"plant.f": f}), ERROR)
    add("f=x/1e-300", spec(**{"plant.f": "x/1e-300"}))
    # gains at 1e300, 1e-300, the documented limits [GAIN_MIN, GAIN_MAX] and just beyond
    beyond = (1e300, 1e-300, GAIN_MAX * (1 + 1e-9), GAIN_MIN * (1 - 1e-9))
    for key in ("controller.rho", "controller.filter.T", "controller.filter.k"):
        for v in beyond:
            add(f"{key}={v!r}", spec(**{key: v}), key)
        for v in (GAIN_MAX, GAIN_MIN):
            add(f"{key}={v!r}", spec(**{key: v}))
    for law, gain in (("pid", "kp"), ("fosm", "beta"), ("ftsmc", "h"), ("cftc", "k2"), ("ntsmc", "rho")):
        add(f"{law}.{gain}=1e300", spec(controller=controller(law, **{gain: 1e300})), f"controller.{gain}")
        add(f"{law}.{gain}=max", spec(controller=controller(law, **{gain: GAIN_MAX})))
        add(f"{law}.{gain}=min", spec(controller=controller(law, **{gain: GAIN_MIN})))
    add("custom.rho=1e300", spec(controller=controller("custom", gains={"rho": 1e300, "beta": 1.0})),
        "controller.gains.rho")
    add("custom.beta=min", spec(controller=controller("custom", gains={"rho": 2.0, "beta": GAIN_MIN})))
    # huge and tiny parameters in f and g (a double's range: the checks must not overflow)
    for v in (1e300, -1e300, 1e-300, 5e-324, 1.7976931348623157e308):
        add(f"param {v:g} in f", spec(**{"plant.f": "a*x", "plant.params": {"a": v}}))
        add(f"param {v:g} in g", spec(**{"plant.g": "a", "plant.params": {"a": v}}))
    # constants at the documented magnitude limits and just beyond
    add("f=1e300*x", spec(**{"plant.f": f"{MAX_CONST_MAGNITUDE!r}*x"}))
    add("f=1e-300*x", spec(**{"plant.f": f"{MIN_CONST_MAGNITUDE!r}*x"}))
    add("f=x/1e300", spec(**{"plant.f": "x/1e300"}))
    add("f=1.0000001e300*x", spec(**{"plant.f": "1.0000001e300*x"}), "plant.f")
    add("f=0.9999999e-300*x", spec(**{"plant.f": "0.9999999e-300*x"}), "plant.f")
    add("f=1e300*x*1e300", spec(**{"plant.f": "1e300*x*1e300"}), "plant.f")
    # every function of the catalogue at edge arguments: defined ones checked, the others refused
    edge = {
        "sin": ("sin(1e300)*x", None), "cos": ("cos(-1e300)*x", None), "tan": ("tan(1.5707963267948966)*x", "tan(pi/2)*x"),
        "asin": ("asin(1)*x", "asin(1.0000001)*x"), "acos": ("acos(-1)*x", "acos(-1.0000001)*x"),
        "atan": ("atan(1e300)*x", None), "atan2": ("atan2(0, -1)*x", "atan2(0, 0)*x"),
        "sinh": ("sinh(690)*x", "sinh(700)*x"), "cosh": ("cosh(-690)*x", "cosh(700)*x"), "tanh": ("tanh(-1e300)*x", None),
        "exp": ("exp(690)*x", "exp(-700)*x"), "log": ("log(1e-300)*x", "log(0)*x"), "sqrt": ("sqrt(0)*x", "sqrt(-1e-300)*x"),
        "abs": ("abs(-1e300)*x", None), "sign": ("sign(0)*x + x", None),
    }  # fmt: skip
    assert set(edge) == {f.name for f in catalogue.FUNCTIONS}, "a function of the catalogue is not in the corpus"
    for name, (good, bad) in edge.items():
        add(f"f={good}", spec(**{"plant.f": good}))
        if bad is not None:
            add(f"f={bad}", spec(**{"plant.f": bad}), "plant.f")
    for f in ("exp(x)", "asin(x)", "acos(y)"):
        add(f"f={f} (undefined in range)", spec(**{"plant.f": f}), ERROR)
    add("f=exp(exp(exp(exp(sin(x)))))", spec(**{"plant.f": "exp(exp(exp(exp(sin(x)))))"}))
    add("f=abs(x)**(2**-64)", spec(**{"plant.f": "abs(x)**(2**-64)"}))
    add("f=x**64", spec(**{"plant.f": "x**64"}))
    add("f=x**65", spec(**{"plant.f": "x**65"}), "plant.f")
    # sample_time at its limits [MIN_SAMPLE_TIME, 1] and just beyond; the default check duration
    for ts, expect in ((MIN_SAMPLE_TIME, CHECKED), (1.0, CHECKED), (MIN_SAMPLE_TIME * (1 - 1e-9), "sample_time"),
                       (1.0 + 1e-9, "sample_time"), (1e-6, CHECKED)):  # fmt: skip
        add(f"Ts={ts!r} default check", make_spec(sample_time=ts, check=None), expect)
    add("Ts=1e-9 check 1 s", spec(sample_time=1e-9), "check.duration")
    # [simulation] with odd references and disturbances (check runs the scenario on the nominal plant)
    sims = [
        # beyond the default input_max = 1000 within the 1 s run: x_d = 1e300 t from the second sample,
        # x_d'' = 64*63 t^62 > 1000 for t > (1000/4032)^(1/62) = 0.978 s, x_d' = 1e6 cos(1e6 t) at t = 0;
        # exp(t) stays below e < 1000 with its derivatives
        ({"reference": "1e300*t"}, beyond_input_max("simulation.reference")), ({"reference": "exp(t)"}, CHECKED),
        ({"reference": "t**64"}, beyond_input_max("simulation.reference")),
        ({"reference": "sin(1e6*t)"}, beyond_input_max("simulation.reference")), ({"disturbance": "1e300"}, CHECKED),
        ({"disturbance": "sign(t - 0.5)"}, CHECKED), ({"disturbance": "1/(t - 0.5)"}, CHECKED),
        ({"disturbance": "log(t)"}, CHECKED), ({"disturbance": "x**64*exp(y)"}, CHECKED),
        ({"reference": "1e300*sin(t)", "x0": 1e300}, beyond_input_max("simulation.x0", "simulation.reference")), ({"reference": "abs(t)"}, "simulation.reference"),
        ({"disturbance": "sin(t)/(1 - 1)"}, "simulation.disturbance"), ({"duration": 1e-4}, CHECKED),
        ({"duration": 3600.0}, "simulation.duration"),
    ]  # fmt: skip
    for extra, expect in sims:
        add(f"sim {extra}", spec(simulation={"duration": 1.0, **extra}), expect)
    # float32: at float's finite normal range and beyond
    f32 = [
        ({"actuator": {"u_min": -1e38, "u_max": 1e38}}, CHECKED), ({"actuator": {"u_min": -1.0, "u_max": 1e39}}, "actuator.u_max"),
        ({"plant.params": {"m": 1e38}, "plant.g": "m"}, CHECKED), ({"plant.params": {"m": 1e-50}, "plant.g": "m"}, "plant.params.m"),
        ({"plant.params": {"m": 1.2e-38}, "plant.g": "m"}, CHECKED), ({"limits": {"state_max": 3e38}}, CHECKED),
        ({"plant.f": "1e39*x"}, "plant.f"), ({"plant.params": {"a": 1e-30, "b": 1e-30}, "plant.g": "a*b"}, ERROR),
        ({"plant.g": "exp(-x**2)"}, ERROR), ({"sample_time": 1e-9}, "check.duration"),
    ]  # fmt: skip
    for extra, expect in f32:
        add(f"f32 {extra}", spec(precision="float32", **extra), expect)
    # other numbers at their extremes
    # a start beyond input_max (the default initial error (1, 0) against input_max = 1e-300, which
    # the spec states: keyed limits.input_max; an initial error of 1e300 against the default 1000)
    for extra, expect in (({"limits": {"input_max": 1e300}}, CHECKED), ({"limits": {"state_max": 1e300}}, CHECKED),
                          ({"limits": {"input_max": 1e-300}}, beyond_input_max("limits.input_max")),
                          ({"actuator": {"u_min": -1e300, "u_max": 1e300}}, CHECKED),
                          ({"actuator": {"u_min": -1e-300, "u_max": 1e-300}}, CHECKED),
                          ({"check": {"duration": 0.5, "initial_errors": [[1e300, 0.0]]}},
                           beyond_input_max("check.initial_errors[0]")),
                          ({"check": {"duration": 0.5, "initial_errors": [[1e-300, -1e-300]]}}, CHECKED),
                          ({"check": {"duration": 0.5, "tolerance": 1e-300}}, CHECKED)):  # fmt: skip
        add(f"extreme {extra}", spec(**extra), expect)
    return rows


CORPUS = _corpus()
CORPUS_IDS = [rid for rid, _, _ in CORPUS]
#: the corpus rows generate also runs on (every expectation among them)
GENERATE = ["g=0.5-fosm", "g=2/3-custom", "g=1.5e-3-pid", "f=x/0", "f=1/x", "controller.rho=1000000000000.0", "param 1e-300 in g",
            "f=sin(1e300)*x", "f=asin(1)*x", "f=exp(690)*x", "Ts=1.0 default check", "sim {'disturbance': '1e300'}",
            "f32 {'plant.params': {'m': 1e+38}, 'plant.g': 'm'}", "f32 {'plant.g': 'exp(-x**2)'}",
            "extreme {'limits': {'input_max': 1e+300}}", "fosm.beta=min"]  # fmt: skip


def test_corpus_size():
    assert len(CORPUS) >= 60 and len(set(CORPUS_IDS)) == len(CORPUS)
    assert set(GENERATE) <= set(CORPUS_IDS)
    kinds = {e if e in (CHECKED, ERROR) else "key" for _, _, e in CORPUS}
    assert kinds == {CHECKED, ERROR, "key"}


#: the corpus in this many parts, so that the xdist workers share it (one part is ~30 s of checks)
CORPUS_PARTS = 8


@pytest.mark.slow
@pytest.mark.parametrize("part", range(CORPUS_PARTS))
def test_corpus_never_internal_error(part, tmp_path, capsys):
    """Every corpus spec through ``check`` (and a subset through ``generate``) in-process: exit 0,
    1 or 2, never 3; no traceback; exit 2 is one line naming the key; a checked design prints its
    summary and exits 1 exactly when a check is an error; generate agrees with check and writes
    everything or nothing.  Entry i is in part i mod CORPUS_PARTS."""
    failures = []
    for i, (rid, doc, expect) in enumerate(CORPUS):
        if i % CORPUS_PARTS != part:
            continue
        path = tmp_path / f"s{i}.toml"
        path.write_text(doc if isinstance(doc, str) else to_toml(doc))
        try:
            rc, out, err = run_main(["check", path], capsys)
            assert_no_internal_error(rc, out, err)
            if rc == 2 and isinstance(expect, tuple):  # refused for a value beyond input_max, each key named
                lines = err.split("\n")
                assert lines[-1] == "" and len(lines) == len(expect) + 1, f"expected {len(expect)} line(s): {err!r}"
                for line, key in zip(lines, expect):
                    assert assert_spec_error(line + "\n") == key, f"names {line}, expected {key}"
                    assert "is beyond [limits] input_max" in line and "faults" in line, line
            elif rc == 2:
                key = assert_spec_error(err)
                assert expect not in (CHECKED, ERROR), f"a valid design was refused: {err.strip()}"
                assert key == expect, f"names {key}, expected {expect}"
            else:
                assert rc != 2 and expect in (CHECKED, ERROR), f"expected exit 2 naming {expect}, got {rc}"
                assert SUMMARY.search(out), out[-400:]
                errors = [ln for ln in out.splitlines() if ln.startswith("  error ")]
                assert (rc == 1) == bool(errors), out[-400:]
                if expect == ERROR:
                    assert rc == 1, "expected a check error"
            if rid in GENERATE:
                target = tmp_path / f"out{i}"
                grc, gout, gerr = run_main(["generate", path, "--out", target], capsys)
                assert_no_internal_error(grc, gout, gerr)
                assert grc == rc, f"generate exit {grc}, check exit {rc}"
                if grc == 0:
                    assert (target / "manifest.json").is_file()
                else:
                    assert not target.exists(), "generate wrote something although it refused"
        except AssertionError as exc:
            failures.append(f"{rid}: {exc}")
    hidden = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert not hidden, f"staging folders left behind: {hidden}"
    assert not failures, "\n".join(failures)
    # each command is bounded by its own timeout (_designer); the corpus's wall time is a figure
    # of the machine, not a verdict (speed goals live in benchmarks/)


# --------------------------------------------------------------------------------------------
# class 2: bounded cost, in a subprocess under an address-space limit and a timeout
# --------------------------------------------------------------------------------------------

ADDRESS_SPACE = 4 << 30  # 4 GiB
FAST = 5.0  # CPU s: a refusal costs at most this (a Python start-up and the spec's parse)


def _limited():  # pragma: no cover -- runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def designer(*args, stdin=None, timeout=60.0, cwd=None):
    """``(exit code, stdout, stderr, seconds)`` of ``python -m designer ARGS`` with at most
    :data:`ADDRESS_SPACE` of memory; ``stdin``: bytes or an open file.  ``seconds`` is the CPU
    time the command and its children used (user + system): the cost a bound is about, which a
    busy machine does not inflate as it does the wall time (``timeout`` still bounds that)."""
    kw = {"input": stdin} if isinstance(stdin, bytes) else {"stdin": stdin if stdin is not None else subprocess.DEVNULL}
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("DESIGNER_DEBUG", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run([sys.executable, "-m", "designer", *map(str, args)], capture_output=True, timeout=timeout,
                       preexec_fn=_limited, cwd=cwd, env=env, check=False, **kw)  # fmt: skip
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return r.returncode, r.stdout.decode(errors="replace"), r.stderr.decode(errors="replace"), cpu


#: expressions that hung the parser, built a number of gigabytes, or overflowed (issue 13, class 2)
HOSTILE_EXPRESSIONS = [
    "((((2**-64)**64)**64)**64)*x",  # the issue's example: 29 characters, > 120 s
    "(((2**-64)**64)**64)*x",  # one level less: exit 3
    "((((2**64)**64)**64)**64)*x",
    "2**2**2**2**2**2*x",
    "9**9**9**9*x",
    "x**99999999999999999999",
    "x**1e300",
    "(1 + 1e-15)**64**64*x",
    "10**15**15*x",
    "exp(exp(exp(exp(exp(exp(10))))))*x",
    "sinh(sinh(sinh(sinh(10))))*x",
    "(" * 300 + "x" + ")" * 300,  # deeper than the parser nests
    "-" * 600 + "x",
    "+".join(["x"] * 10000),  # a 10000-term sum
    "x" + "**x" * 300,
]


@pytest.mark.parametrize("expr", HOSTILE_EXPRESSIONS, ids=lambda e: e[:30])
def test_hostile_expression_refused_fast(expr, tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(spec(**{"plant.f": expr})))
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2, err
    assert_spec_error(err, "plant.f")
    assert seconds < FAST, f"{seconds:.1f} s"


def _custom(**tables) -> dict:
    return spec(controller={"law": "custom", "gains": {"rho": 2.0, "beta": 1.0}, **tables})


def _chain(levels: int) -> dict:
    sig = {"sigma": "e1 + e2", "s0": "e1 + 1"}
    for i in range(1, levels):
        sig[f"s{i}"] = f"(s{i - 1} + 1)*(s{i - 1} + 2)"  # doubles the substituted tree at each level
    sig["tau"] = f"-beta*e2 - rho*sign(sigma) + 1e-300*s{levels - 1}"
    return _custom(signals=sig)


def test_signal_chain_refused_fast(tmp_path):
    """Signals reading signals: 60 levels, each doubling the substituted law, hung check; refused
    at the first signal above MAX_INLINED_NODES."""
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(_chain(60)))
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2 and seconds < FAST, (err, seconds)
    key = assert_spec_error(err)
    assert key.startswith("controller.signals.s") and str(MAX_INLINED_NODES) in err


@pytest.mark.slow
@pytest.mark.parametrize(
    "doc",
    [
        make_spec(sample_time=1e-6, check=None),  # grew to 8 GB
        make_spec(sample_time=MIN_SAMPLE_TIME, check=None),
        spec(**{"plant.f": "(x + y + a + b + c + 1)**64", "plant.params": {"a": 1.0, "b": 2.0, "c": 3.0}}),
        spec(**{"plant.g": "2 + (x + y + a + b + 1)**64", "plant.params": {"a": 1.0, "b": 2.0}}),
        _custom(signals={"sigma": "(e1 + e2 + 1)**64", "tau": "-beta*e2 - rho*sign(sigma)"}),
        _custom(signals={"sigma": "e1 + e2", "tau": "-beta*e2 - rho*sign(sigma)"},
                lyapunov={"V": "(sigma**2 + e1 + 1)**64"}),
        _custom(signals={"sigma": "e1 + e2", "a": "(e1 + 1)**64", "b": "(a + 1)**64",
                         "tau": "-beta*e2 - rho*sign(sigma) - 1e-300*b"}),
        _chain(7),
        spec(**{"plant.params": {f"p{i}": 1.0 + i for i in range(MAX_PLANT_PARAMS)},
                "plant.f": "+".join(f"p{i}*x" for i in range(24))}),
    ],
    ids=["Ts=1e-6", "Ts=1e-9", "f=(x+y+a+b+c+1)**64", "g=2+(...)**64", "custom sigma**64", "custom V**64",
         "custom (a+1)**64", "custom chain 7", "64 parameters"],
)  # fmt: skip
def test_bounded_check(doc, tmp_path):
    """Valid specs at the limits: check finishes within the time and memory bound, with a verdict
    (a check that cannot be carried out is ``unproven``, never a traceback)."""
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(doc))
    rc, out, err, seconds = designer("check", path, timeout=90)
    assert rc in (0, 1), err
    assert SUMMARY.search(out) and "Traceback" not in err, (out[-300:], err)


def test_too_many_parameters(tmp_path):
    doc = spec(**{"plant.params": {f"p{i}": 1.0 for i in range(MAX_PLANT_PARAMS + 1)}})
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(doc))
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2 and seconds < FAST
    assert_spec_error(err, "plant.params")


def test_spec_at_the_size_limit(tmp_path):
    """A spec of exactly MAX_SPEC_BYTES (padded with a comment) is read; one byte more is refused."""
    text = to_toml(fast_spec())
    pad = MAX_SPEC_BYTES - len(text.encode()) - 3
    exact = text + "#" + "x" * pad + "\n"
    exact += " " * (MAX_SPEC_BYTES - len(exact.encode()))
    assert len(exact.encode()) == MAX_SPEC_BYTES
    path = tmp_path / "spec.toml"
    path.write_text(exact)
    rc, out, err, _ = designer("check", path, timeout=60)
    assert rc == 0, err
    path.write_text(exact + " ")
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2 and seconds < FAST
    assert_spec_error(err, "spec")


def test_ten_megabyte_spec(tmp_path):
    path = tmp_path / "big.toml"
    with path.open("wb") as fh:
        fh.write(b"# " + b"x" * (10 * 1024 * 1024) + b"\n")
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2 and seconds < FAST
    assert_spec_error(err, "spec")
    assert str(MAX_SPEC_BYTES) in err


@pytest.mark.parametrize("what", ["/dev/zero", "/dev/urandom", "/dev/null", "directory"])
def test_not_a_regular_file(what, tmp_path):
    path = tmp_path if what == "directory" else Path(what)
    if not path.exists():
        pytest.skip(f"{what} does not exist here")
    rc, out, err, seconds = designer("check", path, timeout=30)
    assert rc == 2 and seconds < FAST, (err, seconds)
    assert_spec_error(err, "spec")


def test_fifo_does_not_block(tmp_path):
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)
    for cmd in (["check", fifo], ["generate", fifo, "--out", tmp_path / "out"]):
        rc, out, err, seconds = designer(*cmd, timeout=10)  # TimeoutExpired: it blocked
        assert rc == 2, err
        assert_spec_error(err, "spec")
        assert "FIFO" in err
    assert not (tmp_path / "out").exists()


def test_stdin_is_read_bounded(tmp_path):
    """``-`` is standard input: the paper example checks; /dev/zero on stdin is refused at the
    size limit instead of read until memory runs out."""
    rc, out, err, _ = designer("check", "-", stdin=PAPER.read_bytes(), timeout=120)
    assert rc == 0, err
    assert "0 error" in out
    with open("/dev/zero", "rb") as zero:
        rc, out, err, seconds = designer("check", "-", stdin=zero, timeout=30)
    assert rc == 2 and seconds < FAST
    assert_spec_error(err, "spec")


@pytest.mark.parametrize("command", ["simulate", "generate", "run"])
def test_long_scenario_refused_and_nothing_written(command, tmp_path):
    """[simulation] duration = 3600 (MemoryError at 9.7 GB, a partial output): exit 2 naming
    simulation.duration, no --out, no hidden staging folder beside it."""
    work = tmp_path / "work"
    work.mkdir()
    path = work / "spec.toml"
    path.write_text(short_paper(3600.0))
    out = work / "out"
    rc, stdout, err, seconds = designer(command, path, "--out", out, timeout=60, cwd=work)
    assert rc == 2 and seconds < FAST, err
    assert_spec_error(err, "simulation.duration")
    assert sorted(p.name for p in work.iterdir()) == ["spec.toml"]


# --------------------------------------------------------------------------------------------
# class 3: dead controllers
# --------------------------------------------------------------------------------------------

DEAD_AT_NOMINAL = [
    ({"plant.g": "a", "plant.params": {"a": 0.0}}, "plant.g"),
    ({"plant.g": "a - b", "plant.params": {"a": 1.5, "b": 1.5}}, "plant.g"),
    ({"plant.f": "x/a", "plant.params": {"a": 0.0}}, "plant.f"),
    ({"plant.g": "a**2 - 1", "plant.params": {"a": -1.0}}, "plant.g"),
    ({"plant.g": "1 - cos(a)", "plant.params": {"a": 0.0}}, "plant.g"),
    ({"plant.g": "a*x", "plant.params": {"a": 0.0}}, "plant.g"),
    ({"plant.f": "y*log(a)", "plant.params": {"a": 0.0}}, "plant.f"),
]


@pytest.mark.parametrize("changes, key", DEAD_AT_NOMINAL, ids=lambda v: str(v)[:40])
def test_dead_at_nominal_values_is_exit2(changes, key, tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(spec(**changes)))
    for argv in (["check", path], ["generate", path, "--out", tmp_path / "out"]):
        rc, out, err = run_main(argv, capsys)
        assert rc == 2 and out == ""
        assert_spec_error(err, key)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


#: g vanishing, or f undefined, somewhere in |x|, |y| <= input_max at the nominal values: an error
DEAD_IN_RANGE = [
    {"plant.g": "x"},
    {"plant.g": "sin(x)"},
    {"plant.g": "y"},
    {"plant.g": "x - 999"},
    {"plant.g": "1 + sin(x)"},  # touches 0 at -pi/2 without changing sign
    {"plant.g": "(x - 0.3)**2"},
    {"plant.g": "exp(-x**2)"},  # positive over the reals, 0 in doubles for |x| > 27
    {"plant.g": "a*b", "plant.params": {"a": 1e-300, "b": 1e-300}},  # 0 in doubles
    {"plant.g": "a*b", "plant.params": {"a": 1e300, "b": 1e300}},  # inf in doubles
    {"plant.f": "1/(x - 3.5)"},  # a pole between the grid points
    {"plant.f": "log(abs(x))"},
]


@pytest.mark.slow
@pytest.mark.parametrize("changes", DEAD_IN_RANGE, ids=lambda v: str(v)[:40])
def test_dead_in_operating_range_is_a_check_error(changes, tmp_path, capsys):
    """check: exit 1 with (g0) an error; generate: exit 1, nothing written."""
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(fast_spec(**changes)))
    rc, out, err = run_main(["check", path], capsys)
    assert rc == 1, out
    g0 = [ln for ln in out.splitlines() if "(g0)" in ln]
    assert len(g0) == 1 and g0[0].startswith("  error   violated"), g0
    rc, out, err = run_main(["generate", path, "--out", tmp_path / "out"], capsys)
    assert rc == 1 and "nothing written" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


@pytest.mark.parametrize("changes", [{"plant.g": "2 + sin(x)"}, {"plant.g": "1 + x**2"}, {"plant.g": "exp(-x**2/1e7)"},
                                     {"plant.f": "-(9.81/0.5)*sin(x) - 0.1*y"}, {"plant.g": "x - 2", "limits": {"input_max": 1.0}}],
                         ids=lambda v: str(v)[:40])  # fmt: skip
def test_live_controllers_pass_g0(changes, tmp_path, capsys):
    """The other side of the rule: g bounded away from 0 over the range, f finite -- (g0) passes."""
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(fast_spec(**changes)))
    rc, out, err = run_main(["check", path], capsys)
    g0 = [ln for ln in out.splitlines() if "(g0)" in ln]
    assert len(g0) == 1 and g0[0].startswith("  pass"), g0
    assert rc == 0, out


# --------------------------------------------------------------------------------------------
# class 11: the output directory
# --------------------------------------------------------------------------------------------


@pytest.fixture
def fast_path(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(fast_spec()))
    return path


#: what generate writes for the fast spec
FILES = ["CMakeLists.txt", "Makefile", "manifest.json", "t_ctl.c", "t_ctl.h", "t_ctl_example.c", "t_ctl_ref.py"]


@pytest.mark.parametrize("value", ["", " ", "\t"])
@pytest.mark.parametrize("command", ["generate", "simulate", "analyze", "sweep", "run"])
def test_empty_out_refused(command, value, tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = [command] + ([] if command == "run" else [str(PAPER)]) + ["--out", value]
    if command == "run":
        argv.insert(1, str(PAPER))
    rc, out, err = run_main(argv, capsys)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("designer: invalid argument: --out:") and "empty" in err, err
    assert not list(work.iterdir()), "something was written into the current directory"


@pytest.mark.parametrize("command", ["generate", "simulate", "run"])
def test_dangling_symlink_refused(command, tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(short_paper(0.5) if command != "generate" else to_toml(fast_spec()))
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "missing" / "deep" / "target")
    rc, out, err = run_main([command, path, "--out", link], capsys)
    assert rc == 1
    assert err.count("\n") == 1 and "symbolic link" in err, err
    assert not (tmp_path / "missing").exists(), "the link's target (or its parent) was created"
    assert link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["link", "spec.toml"]


@pytest.mark.parametrize("command", ["generate", "simulate"])
def test_out_is_a_file_refused(command, tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(short_paper(0.5) if command != "generate" else to_toml(fast_spec()))
    target = tmp_path / "afile"
    target.write_text("keep me")
    rc, out, err = run_main([command, path, "--out", target], capsys)
    assert rc == 1 and err.count("\n") == 1 and "not a directory" in err, err
    assert target.read_text() == "keep me"


def test_staged_inside_an_existing_directory(fast_path, tmp_path, monkeypatch, capsys):
    """Into an existing DIR every file is moved from a staging folder inside DIR (a rename within
    one file system, whatever DIR's parent is), the manifest last."""
    from designer.util import files

    out = tmp_path / "out"
    out.mkdir()
    moves = []
    real = os.replace

    def record(src, dst):
        if Path(dst).parent == out:  # not the proof cache's own atomic writes
            moves.append((Path(src), Path(dst)))
        return real(src, dst)

    monkeypatch.setattr(files.os, "replace", record)
    rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)
    assert rc == 0, err
    assert [d.name for _, d in moves][-1] == "manifest.json"
    assert sorted(d.name for _, d in moves) == FILES
    for src, dst in moves:
        assert src.parent.parent == out and src.parent.name.startswith(f"{STAGE_PREFIX}{os.getpid()}-"), src
        assert dst.parent == out
    assert sorted(p.name for p in out.iterdir()) == FILES


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


#: a writer killed after staging its first file: what SIGKILL leaves behind
_KILLED_WRITER = """
import os, signal, sys
import designer.util.files as files
real = files._fill
def fill(stage, data):
    (stage / "t_ctl.c").write_text("partial")
    os.kill(os.getpid(), signal.SIGKILL)
files._fill = fill
files.write_files({"t_ctl.c": "x", "manifest.json": "{}"}, sys.argv[1])
"""


@pytest.mark.parametrize("existing", [False, True], ids=["new DIR", "existing DIR"])
def test_killed_writer_leaves_nothing_the_next_write_keeps(existing, fast_path, tmp_path, capsys):
    """SIGKILL mid-write leaves a staging folder (never a half-written DIR); the next write removes
    it, and a live writer's staging folder is kept."""
    out = tmp_path / "out"
    if existing:
        out.mkdir()
    r = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(out)], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                       check=False)  # fmt: skip
    assert r.returncode == -signal.SIGKILL
    where = out if existing else tmp_path
    stale = [p for p in where.iterdir() if p.name.startswith(STAGE_PREFIX)]
    assert len(stale) == 1 and (stale[0] / "t_ctl.c").read_text() == "partial"
    assert existing == out.exists(), "a killed writer left a visible DIR"
    # and one of a writer that is still running (this process): not touched
    live = where / f"{STAGE_PREFIX}{os.getpid()}-{'' if existing else 'out.'}live"
    live.mkdir()
    rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)
    assert rc == 0, err
    assert not stale[0].exists(), "the killed writer's staging folder is still there"
    assert live.is_dir()
    live.rmdir()
    assert sorted(p.name for p in out.iterdir()) == FILES
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_stale_staging_of_dead_pids_cleaned(fast_path, tmp_path, capsys):
    dead = _dead_pid()
    out = tmp_path / "out"
    out.mkdir()
    inside = out / f"{STAGE_PREFIX}{dead}-abc"
    beside = tmp_path / f"{STAGE_PREFIX}{dead}-out.xyz"
    other = tmp_path / f"{STAGE_PREFIX}{dead}-elsewhere.xyz"  # another target's: not ours to judge now
    for d in (inside, beside, other):
        d.mkdir()
        (d / "junk").write_text("junk")
    rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)
    assert rc == 0, err
    assert not inside.exists() and not beside.exists()
    assert other.exists()
    assert sorted(p.name for p in out.iterdir()) == FILES


def _can_mount() -> str | None:
    """None when tmpfs can be mounted here, else why not."""
    if os.geteuid() != 0:
        return "mounting a tmpfs needs root"
    if shutil.which("mount") is None:
        return "no mount command"
    return None


@contextlib.contextmanager
def _tmpfs(where: Path, ro: bool = False):
    where.mkdir(exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(where)], capture_output=True, text=True,
                       check=False)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=False)


def test_mount_point_as_out(fast_path, tmp_path, capsys):
    """A DIR that is a mount point (staging in its parent failed: "Invalid cross-device link")."""
    why = _can_mount()
    if why:
        pytest.skip(why)
    with _tmpfs(tmp_path / "mnt") as mnt:
        rc, _, err = run_main(["generate", fast_path, "--out", mnt], capsys)
        assert rc == 0, err
        assert sorted(p.name for p in mnt.iterdir()) == FILES
        rc, _, err = run_main(["generate", fast_path, "--out", mnt], capsys)  # and over itself
        assert rc == 0, err
        assert sorted(p.name for p in mnt.iterdir()) == FILES
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_read_only_parent(fast_path, tmp_path, capsys):
    """A writable DIR whose parent is read-only.  As a user: the parent chmod 0555.  As root (who
    writes through any mode): the parent a read-only tmpfs and DIR a writable one mounted on it."""
    if os.geteuid() != 0:
        parent = tmp_path / "ro"
        (parent / "out").mkdir(parents=True)
        parent.chmod(0o555)
        try:
            if os.access(parent, os.W_OK):
                pytest.skip("chmod 0555 does not make the parent read-only here")
            rc, _, err = run_main(["generate", fast_path, "--out", parent / "out"], capsys)
            assert rc == 0, err
            assert sorted(p.name for p in (parent / "out").iterdir()) == FILES
            assert sorted(p.name for p in parent.iterdir()) == ["out"]
        finally:
            parent.chmod(0o755)
        return
    why = _can_mount()
    if why:
        pytest.skip(why)
    parent = tmp_path / "ro"
    with _tmpfs(parent):
        (parent / "out").mkdir()
        with _tmpfs(parent / "out") as out:
            r = subprocess.run(["mount", "-o", "remount,ro", str(parent)], capture_output=True, text=True, check=False)
            if r.returncode != 0:
                pytest.skip(f"cannot remount read-only: {r.stderr.strip()}")
            with pytest.raises(OSError):
                (parent / "probe").write_text("x")  # the parent really is read-only
            rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)
            assert rc == 0, err
            assert sorted(p.name for p in out.iterdir()) == FILES
            # a new DIR under the read-only parent: a clean refusal, not a traceback
            rc, _, err = run_main(["generate", fast_path, "--out", parent / "new"], capsys)
            last = err.strip().splitlines()[-1]
            assert rc == 1 and last.startswith("designer: error: ") and "Read-only" in last, err
            assert "Traceback" not in err


@pytest.mark.parametrize("mask, dmode, fmode", [(0o022, 0o755, 0o644), (0o077, 0o700, 0o600), (0o002, 0o775, 0o664)])
def test_outputs_respect_the_umask(mask, dmode, fmode, fast_path, tmp_path, capsys):
    old = os.umask(mask)
    try:
        out = tmp_path / "new" / "out"
        rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)
        assert rc == 0, err
        assert stat.S_IMODE(out.stat().st_mode) == dmode
        assert stat.S_IMODE(out.parent.stat().st_mode) == dmode
        for p in out.iterdir():
            assert stat.S_IMODE(p.stat().st_mode) == fmode, p
        rc, _, err = run_main(["generate", fast_path, "--out", out], capsys)  # rewritten in place
        assert rc == 0, err
        for p in out.iterdir():
            assert stat.S_IMODE(p.stat().st_mode) == fmode, p
    finally:
        os.umask(old)


# --------------------------------------------------------------------------------------------
# class 12 (CLI): messages
# --------------------------------------------------------------------------------------------

_BASE = to_toml(fast_spec())

DUPLICATES = [
    (_BASE.replace("sample_time = ", "sample_time = 1e-4\nsample_time = ", 1), "sample_time"),
    (_BASE.replace("[plant]\n", "[plant]\nf = 'x'\n", 1), "plant.f"),
    (_BASE.replace("[plant]\n", "[plant]\n\"g\" = '1'\n", 1), "plant.g"),
    (_BASE + "\n[plant]\ng = '2'\n", "plant"),
    (_BASE + "\n[check]\ntolerance = 0.01\n", "check"),
    (_BASE.replace("[plant]\n", "[plant]\nparams = { m = 1.0, m = 2.0 }\n", 1).replace("[plant.params]\n", "", 1),
     "plant.params.m"),
    ("name = 't_ctl'\nsample_time = 1e-4\nplant = { f = '0', g = '1', g = '2' }\n", "plant.g"),
    ("name = 't_ctl'\ncontroller = { law = 'fosm', filter = { T = 0.01, T = 0.02 } }\n", "controller.filter.T"),
    ("name = 't_ctl'\nplant.f = '0'\nplant.f = '1'\n", "plant.f"),
    ("name = 't_ctl'\nplant.f = '0'\n[plant]\ng = '1'\n", "plant"),
]  # fmt: skip


@pytest.mark.parametrize("text, key", DUPLICATES, ids=[k for _, k in DUPLICATES])
def test_duplicate_key_named(text, key, tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    rc, out, err = run_main(["check", path], capsys)
    assert rc == 2
    assert_spec_error(err, key)
    assert "twice" in err and "column" not in err


def _stdin(monkeypatch, data: bytes):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


def test_stdin_check(monkeypatch, capsys):
    _stdin(monkeypatch, to_toml(fast_spec()).encode())
    rc, out, err = run_main(["check", "-"], capsys)
    assert rc == 0, err
    assert SUMMARY.search(out)


def test_stdin_generate(monkeypatch, tmp_path, capsys):
    text = to_toml(fast_spec())
    _stdin(monkeypatch, text.encode())
    out = tmp_path / "out"
    rc, _, err = run_main(["generate", "-", "--out", out], capsys)
    assert rc == 0, err
    man = json.loads((out / "manifest.json").read_text())
    assert man["spec_source"] == text


@pytest.mark.slow
def test_stdin_simulate(monkeypatch, tmp_path, capsys):
    _stdin(monkeypatch, short_paper(1.0).encode())
    out = tmp_path / "sim"
    rc, _, err = run_main(["simulate", "-", "--out", out, "--json"], capsys)
    assert rc == 0, err
    assert (out / "metrics.json").is_file()


@pytest.mark.parametrize("data, key", [(b"name = \n", "spec"), (b"x" * (MAX_SPEC_BYTES + 1), "spec"),
                                       (b"\xff\xfe", "spec")])  # fmt: skip
def test_stdin_refusals(data, key, monkeypatch, tmp_path, capsys):
    for argv in (["check", "-"], ["generate", "-", "--out", tmp_path / "out"], ["simulate", "-", "--out", tmp_path / "s"]):
        _stdin(monkeypatch, data)
        rc, out, err = run_main(argv, capsys)
        assert rc == 2
        assert_spec_error(err, key)
    assert not (tmp_path / "out").exists() and not (tmp_path / "s").exists()
