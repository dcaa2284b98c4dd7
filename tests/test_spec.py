"""Spec loading: every malformed spec is one line naming the key, exit 2, nothing written,
nothing executed (issue 6, item 1)."""

import tomllib
import os
import tempfile

import pytest

from conftest import EXAMPLES, make_spec, to_toml
from designer.cli import main
from designer.errors import SpecError
from designer.spec import MAX_SPEC_BYTES, load_spec, parse_spec

#: the injection payloads below would create this file if anything ever executed them
MARK = os.path.join(tempfile.gettempdir(), f"designer_pwned_marker_{os.getpid()}")
TOUCH = f"__import__('os').system('touch {MARK}')"
C_TOUCH = f'"; system("touch {MARK}"); "'


class Raw(str):
    """A row given as TOML text (for keys to_toml cannot spell: quotes, newlines, non-ASCII)."""


_BASE_TOML = to_toml(make_spec())


def with_param(line: str) -> Raw:
    """The base spec with one raw line in [plant.params]."""
    return Raw(_BASE_TOML.replace("[plant.params]\n", f"[plant.params]\n{line}\n", 1))


def spec_bytes(row) -> bytes:
    if isinstance(row, bytes):
        return row
    if isinstance(row, Raw):
        return row.encode("utf-8")
    return to_toml(make_spec(**row)).encode("utf-8")


def _params(**values):
    """Changes giving [plant.params] exactly ``values`` (g stays 1 unless changed)."""
    return {"plant.params": dict(values)}


def _f32(**changes):
    return {"precision": "float32", **changes}


#: issue 13 (hardening, round two): every example of the issue and its variants, each exit 2
ISSUE_13 = [
    # --- 1/2: constant sub-expressions that are not finite or not bounded, evaluated before sympy builds them
    ({"plant.f": "x/0"}, "plant.f"),
    ({"plant.f": "x/(1-1)"}, "plant.f"),
    ({"plant.f": "x/(pi - pi)"}, "plant.f"),
    ({"plant.f": "x/sin(pi)"}, "plant.f"),
    ({"plant.f": "x/(sqrt(2)**2 - 2)"}, "plant.f"),
    ({"plant.f": "x/(1 - cos(0))"}, "plant.f"),
    ({"plant.f": "x*0**-1"}, "plant.f"),
    ({"plant.f": "0**0*x"}, "plant.f"),
    ({"plant.f": "x**(1/(2-2))"}, "plant.f"),
    ({"plant.f": "log(0)*x"}, "plant.f"),
    ({"plant.f": "log(-1)*x"}, "plant.f"),
    ({"plant.f": "asin(2)*x"}, "plant.f"),
    ({"plant.f": "(-8)**(1/3)*x"}, "plant.f"),
    ({"plant.f": "atan2(0, 0)*x"}, "plant.f"),
    ({"plant.f": "tan(pi/2)*x"}, "plant.f"),
    ({"plant.g": "1/(3 - 3)"}, "plant.g"),
    ({"plant.f": "((((2**-64)**64)**64)**64)*x"}, "plant.f"),
    ({"plant.f": "(((2**-64)**64)**64)*x"}, "plant.f"),
    ({"plant.f": "((2**-64)**64)*x"}, "plant.f"),
    ({"plant.f": "((((2**64)**64)**64)**64)*x"}, "plant.f"),
    ({"plant.f": "((((x+1)**64)**64)**64)**64"}, "plant.f"),
    ({"plant.f": "(x**64*x**64)**64"}, "plant.f"),
    ({"plant.f": "x**64*x"}, "plant.f"),
    ({"plant.f": "((10**15/(10**15-1))**64)**64*x"}, "plant.f"),
    ({"plant.f": "1e300*x*1e300"}, "plant.f"),
    ({"plant.f": "x/(1e-300*1e-300)"}, "plant.f"),
    ({"plant.f": "1e-301*x"}, "plant.f"),
    ({"plant.f": "exp(exp(exp(10)))*x"}, "plant.f"),
    ({"plant.f": "exp(700)*x"}, "plant.f"),
    ({"simulation": {"duration": 1.0, "disturbance": "sin(t)/(1 - 1)"}}, "simulation.disturbance"),
    ({"simulation": {"duration": 1.0, "reference": "((((2**-64)**64)**64)**64)*t"}}, "simulation.reference"),
    ({"simulation": {"duration": 1.0, "plant": {"f": "x/0", "g": "1"}}}, "simulation.plant.f"),
    # --- 1: gains beyond the range every check can evaluate (rho = 1e300 overflowed in (k), (m))
    ({"controller.rho": 1e300}, "controller.rho"),
    ({"controller.rho": 1e-300}, "controller.rho"),
    ({"controller.filter.T": 1e300}, "controller.filter.T"),
    ({"controller.filter.T": 1e-13}, "controller.filter.T"),
    ({"controller.filter.k": 1e13}, "controller.filter.k"),
    ({"controller": {"law": "pid", "kp": 1e300, "ki": 1.0, "kd": 1.0}}, "controller.kp"),
    ({"controller": {"law": "ftsmc", "mu": 10.0, "alpha": 0.5, "lam": 5.0, "h": 1e300}}, "controller.h"),
    ({"controller": {"law": "fosm", "rho": 2.0, "beta": 1e-20}}, "controller.beta"),
    # --- 2: runs whose length grows with duration/Ts beyond the limit; Ts below its range
    ({"sample_time": 1e-12}, "sample_time"),
    ({"sample_time": 1e-300}, "sample_time"),
    ({"check": {"duration": 600.0}}, "check.duration"),
    ({"sample_time": 1e-6, "check": {"duration": 5.0}}, "check.duration"),
    ({"simulation": {"duration": 3600.0}}, "simulation.duration"),
    ({"simulation": {"duration": 200.0}}, "simulation.duration"),
    ({"sample_time": 1e-6, "check": {"duration": 1.0}, "simulation": {"duration": 2.0}}, "simulation.duration"),
    # --- 3: f or g undefined, or g vanishing, at the spec's parameter values
    ({"plant.g": "a", **_params(a=0.0)}, "plant.g"),
    ({"plant.g": "a - b", **_params(a=1.5, b=1.5)}, "plant.g"),
    ({"plant.g": "a*b - c", **_params(a=2.0, b=3.0, c=6.0)}, "plant.g"),
    ({"plant.g": "sin(a)", **_params(a=0.0)}, "plant.g"),
    ({"plant.g": "a*x", **_params(a=0.0)}, "plant.g"),
    ({"plant.g": "1 + 1/a", **_params(a=0.0)}, "plant.g"),
    ({"plant.f": "x/a", **_params(a=0.0)}, "plant.f"),
    ({"plant.f": "log(a)*x", **_params(a=0.0)}, "plant.f"),
    ({"plant.f": "y/(a - b)", **_params(a=2.0, b=2.0)}, "plant.f"),
    ({"simulation": {"duration": 1.0, "plant": {"f": "0", "g": "m", "params": {"m": 0.0}}}}, "simulation.plant.g"),
    # --- 7: parameter names that are C library identifiers or predefined macros; spec names that are headers
    *[(with_param(f"{n} = 1.0"), f"plant.params.{n}") for n in (
        "NULL", "NAN", "INFINITY", "HUGE_VAL", "FP_NAN", "EOF", "errno", "INT_MAX", "DBL_MAX", "FLT_EPSILON",
        "linux", "unix", "i386", "powerpc", "PPC", "M_PI", "M_E", "I", "complex", "bool", "true", "stdin",
        "BUFSIZ", "SIGINT", "EINVAL", "RAND_MAX", "CHAR_BIT", "LC_ALL", "printf", "memcpy", "offsetof", "MAXFLOAT",
        "vector", "pixel")],
    *[({"name": n}, "name") for n in ("features", "unistd", "endian", "malloc", "alloca", "pthread", "memory",
                                       "errno", "values", "sched", "poll")],
    # --- 8: float32 specs: every number the float code is printed with is a normal float
    (_f32(actuator={"u_min": -1e39, "u_max": 1e39}), "actuator.u_min"),
    (_f32(actuator={"u_min": -1.0, "u_max": 1e39}), "actuator.u_max"),
    (_f32(limits={"state_max": 1e39}), "limits.state_max"),
    (_f32(limits={"input_max": 1e39}), "limits.input_max"),
    (_f32(limits={"state_max": 1e-40}), "limits.state_max"),
    (_f32(**{"plant.params": {"m": 1e39}}), "plant.params.m"),
    (_f32(**{"plant.params": {"m": 1e-50}}), "plant.params.m"),
    (_f32(**{"plant.f": "1e39*x"}), "plant.f"),
    (_f32(**{"plant.g": "1 + 1e-40*x"}), "plant.g"),
    # --- 12: a key or table given twice names the key
    (b"name = 'a'\nsample_time = 1e-4\nsample_time = 2e-4\n", "sample_time"),
    (Raw(_BASE_TOML.replace("[plant]\n", "[plant]\nf = 'x'\n", 1)), "plant.f"),
    (Raw(_BASE_TOML.replace("[plant.params]\n", "[plant.params]\nm = 1.0\nm = 2.0\n", 1)), "plant.params.m"),
    (Raw(_BASE_TOML + "\n[plant]\ng = '2'\n"), "plant"),
    (Raw(_BASE_TOML + "\n[controller.filter]\nT = 0.02\n"), "controller.filter"),
]

# (changes to the base spec, key the message must name)
BAD = [
    ({"name": None}, "name"),
    ({"name": 7}, "name"),
    ({"name": "PaperSim"}, "name"),
    ({"name": "int"}, "name"),
    ({"name": "while"}, "name"),
    ({"name": "math"}, "name"),
    ({"name": "caf\u00e9"}, "name"),
    ({"name": "a b"}, "name"),
    ({"name": 'x"; system("ls'}, "name"),
    ({"name": "x*/"}, "name"),
    ({"name": "x\ny"}, "name"),
    ({"name": "_x"}, "name"),
    ({"name": "a" * 40}, "name"),
    ({"sample_time": None}, "sample_time"),
    ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": -1e-4}, "sample_time"),
    ({"sample_time": "1e-4"}, "sample_time"),
    ({"sample_time": float("nan")}, "sample_time"),
    ({"sample_time": float("inf")}, "sample_time"),
    ({"sample_time": True}, "sample_time"),
    ({"precision": "float16"}, "precision"),
    ({"plant": None}, "plant"),
    ({"plant.f": None}, "plant.f"),
    ({"plant.g": None}, "plant.g"),
    ({"plant.f": "z"}, "plant.f"),
    ({"plant.f": "x +"}, "plant.f"),
    ({"plant.f": "__import__('os').system('touch " + MARK + "')"}, "plant.f"),
    ({"plant.f": "x.real"}, "plant.f"),
    ({"plant.f": "x" + "+x" * 600}, "plant.f"),
    ({"plant.g": "0"}, "plant.g"),
    ({"plant.g": 1}, "plant.g"),
    ({"plant.params.m": "1.0"}, "plant.params.m"),
    ({"plant.params.m": float("nan")}, "plant.params.m"),
    ({"plant.params.if": 1.0}, "plant.params.if"),
    ({"plant.params.rho": 1.0}, "plant.params.rho"),
    ({"plant.params.sigma": 1.0}, "plant.params.sigma"),
    ({"plant.params.sin": 1.0}, "plant.params.sin"),
    ({"plant.params.__class__": 1.0}, "plant.params.__class__"),
    ({"plant.extra": 1}, "plant.extra"),
    ({"controller": None}, "controller"),
    ({"controller.law": "lqr"}, "controller.law"),
    ({"controller.p": None}, "controller.p"),
    ({"controller.p": 4}, "controller.p"),
    ({"controller.q": 2}, "controller.q"),
    ({"controller.p": 5.0}, "controller.p"),
    ({"controller.p": 7}, "controller.p"),
    ({"controller.p": 1, "controller.q": 3}, "controller.p"),
    ({"controller.p": -5}, "controller.p"),
    ({"controller.rho": 0.0}, "controller.rho"),
    ({"controller.rho": -2.0}, "controller.rho"),
    ({"controller.rho": "2"}, "controller.rho"),
    ({"controller.filter": None}, "controller.filter"),
    ({"controller.filter.order": 3}, "controller.filter.order"),
    ({"controller.filter.T": 0.0}, "controller.filter.T"),
    ({"controller.filter.T": -0.01}, "controller.filter.T"),
    ({"controller.filter.k": 0.0}, "controller.filter.k"),
    ({"controller.filter.k": None}, "controller.filter.k"),
    ({"controller.filter.order": 1}, "controller.filter.k"),
    ({"controller.filter.zeta": 1.0}, "controller.filter.zeta"),
    ({"controller.gain": 1.0}, "controller.gain"),
    ({"actuator": {"u_min": 1.0, "u_max": -1.0}}, "actuator.u_max"),
    ({"actuator": {"u_min": 1.0}}, "actuator.u_max"),
    ({"actuator": {"u_min": -1.0, "u_max": float("inf")}}, "actuator.u_max"),
    ({"check": {"initial_errors": [[0.0, 0.0]]}}, "check.initial_errors[0]"),
    ({"check": {"initial_errors": [[1.0]]}}, "check.initial_errors[0]"),
    ({"check": {"duration": -1.0}}, "check.duration"),
    ({"unknown_top": 1}, "unknown_top"),
    # --- every required key missing / of the wrong type / out of range
    ({"controller.q": None}, "controller.q"),
    ({"controller.rho": None}, "controller.rho"),
    ({"controller.filter.order": None}, "controller.filter.order"),
    ({"controller.filter.T": None}, "controller.filter.T"),
    ({"controller.q": 4}, "controller.q"),
    ({"controller.q": 0}, "controller.q"),
    ({"controller.q": 3.0}, "controller.q"),
    ({"controller.p": 3, "controller.q": 5}, "controller.p"),
    ({"controller.p": 9, "controller.q": 3}, "controller.p"),
    ({"controller.p": True}, "controller.p"),
    ({"controller.filter.order": 0}, "controller.filter.order"),
    ({"controller.filter.order": 1.5}, "controller.filter.order"),
    ({"controller.filter.order": "2"}, "controller.filter.order"),
    ({"controller.filter.T": "0.01"}, "controller.filter.T"),
    ({"controller.filter.k": -1.0}, "controller.filter.k"),
    ({"controller.filter.k": True}, "controller.filter.k"),
    ({"controller.filter": 2}, "controller.filter"),
    ({"controller.estimator": "magic"}, "controller.estimator"),
    ({"controller.law": 3}, "controller.law"),
    ({"controller.law": "NTSM_UDE"}, "controller.law"),
    ({"plant": "x"}, "plant"),
    ({"plant.params": [1.0]}, "plant.params"),
    ({"precision": 64}, "precision"),
    ({"actuator": "on"}, "actuator"),
    ({"actuator": {"u_min": -1.0, "u_max": 1.0, "anti_windup": "yes"}}, "actuator.anti_windup"),
    ({"actuator": {"u_min": -1.0, "u_max": 1.0, "extra": 1}}, "actuator.extra"),
    ({"limits": {"state_max": 0.0}}, "limits.state_max"),
    ({"limits": {"input_max": -1.0}}, "limits.input_max"),
    ({"limits": {"extra": 1.0}}, "limits.extra"),
    ({"check": {"tolerance": 2.0}}, "check.tolerance"),
    ({"simulation": {"duration": 1e9}}, "simulation.duration"),
    ({"simulation": {"x0": 0.0}}, "simulation.duration"),
    ({"simulation": {"duration": 1.0, "compare": {"lqr": {}}}}, "simulation.compare.lqr"),
    # --- NaN and inf (TOML spells them nan, inf)
    ({"controller.rho": float("inf")}, "controller.rho"),
    ({"controller.filter.T": float("nan")}, "controller.filter.T"),
    ({"controller.filter.k": float("-inf")}, "controller.filter.k"),
    ({"actuator": {"u_min": float("-inf"), "u_max": 1.0}}, "actuator.u_min"),
    ({"limits": {"state_max": float("inf")}}, "limits.state_max"),
    ({"check": {"duration": float("nan")}}, "check.duration"),
    (with_param("m = nan"), "plant.params.m"),
    (with_param("m = -inf"), "plant.params.m"),
    ({"plant.f": "nan"}, "plant.f"),
    ({"plant.f": "1e999*x"}, "plant.f"),
    ({"plant.f": "exp(1000)"}, "plant.f"),
    ({"plant.f": "1/0"}, "plant.f"),
    # --- unknown symbols, syntax errors, size limits
    ({"plant.f": "sin(x"}, "plant.f"),
    ({"plant.f": "x ^ 2"}, "plant.f"),
    ({"plant.f": "x if y else 1"}, "plant.f"),
    ({"plant.f": "[x]"}, "plant.f"),
    ({"plant.f": "x[0]"}, "plant.f"),
    ({"plant.f": "sin(x=1)"}, "plant.f"),
    ({"plant.f": "(z := 1)"}, "plant.f"),
    ({"plant.f": ""}, "plant.f"),
    ({"plant.f": "sin"}, "plant.f"),
    ({"plant.f": "x" * 1001}, "plant.f"),
    ({"plant.f": "x+" * 150 + "x"}, "plant.f"),
    ({"plant.f": "-" * 150 + "x"}, "plant.f"),
    ({"plant.f": "(" * 300 + "x" + ")" * 300}, "plant.f"),
    ({"plant.f": "x**1000"}, "plant.f"),
    ({"plant.f": "9**9**9"}, "plant.f"),
    ({"plant.f": "1" * 400}, "plant.f"),
    ({"simulation": {"duration": 1.0, "disturbance": "q"}}, "simulation.disturbance"),
    ({"simulation": {"duration": 1.0, "reference": "abs(t)"}}, "simulation.reference"),
    # --- Python injection in expressions
    ({"plant.g": TOUCH}, "plant.g"),
    ({"plant.f": f"(lambda: {TOUCH})()"}, "plant.f"),
    ({"plant.f": "().__class__.__bases__[0].__subclasses__()"}, "plant.f"),
    ({"plant.f": "sin.__globals__"}, "plant.f"),
    ({"plant.g": "eval('1')"}, "plant.g"),
    ({"plant.g": "open('/etc/passwd')"}, "plant.g"),
    ({"plant.f": "x; import os"}, "plant.f"),
    ({"simulation": {"duration": 1.0, "reference": TOUCH}}, "simulation.reference"),
    ({"simulation": {"duration": 1.0, "disturbance": f"[{TOUCH} for t in (1,)]"}}, "simulation.disturbance"),
    # --- C injection, comment terminators and newlines in expressions
    ({"plant.f": "x" + C_TOUCH}, "plant.f"),
    ({"plant.f": 'x */ system("ls"); /*'}, "plant.f"),
    ({"plant.f": "x // comment"}, "plant.f"),
    ({"plant.f": "x\n+ y"}, "plant.f"),
    ({"plant.f": "x\u00b7y"}, "plant.f"),
    ({"plant.f": "x\u2028+y"}, "plant.f"),
    # --- injection, keywords, case and non-ASCII in parameter names (TOML keys)
    (with_param(f'"{TOUCH}" = 1.0'), f"plant.params.{TOUCH}"),
    (with_param('"m\\"; system(\\"ls" = 1.0'), 'plant.params.m"; system("ls'),
    (with_param('"m*/" = 1.0'), "plant.params.m*/"),
    (with_param('"m/*" = 1.0'), "plant.params.m/*"),
    (with_param('"m\\nn" = 1.0'), "plant.params.m\\nn"),
    (with_param('"m\\u0000" = 1.0'), "plant.params.m\\x00"),
    (with_param('"\u03bc" = 1.0'), "plant.params.\u03bc"),
    (with_param('"x.real" = 1.0'), "plant.params.x.real"),
    (with_param("None = 1.0"), "plant.params.None"),
    (with_param("static = 1.0"), "plant.params.static"),
    (with_param("_m = 1.0"), "plant.params._m"),
    (with_param("a" * 40 + " = 1.0"), "plant.params." + "a" * 40),
    (with_param("m = true"), "plant.params.m"),
    (with_param("m = {a = 1}"), "plant.params.m"),
    (Raw(_BASE_TOML + '"a\\nb" = 1\n'), "check.a\\nb"),
    # --- injection, keywords, case and non-ASCII in `name`
    ({"name": TOUCH}, "name"),
    ({"name": "a" + C_TOUCH}, "name"),
    ({"name": "a/*"}, "name"),
    ({"name": "a\r\nb"}, "name"),
    ({"name": "a\u0000b"}, "name"),
    ({"name": ""}, "name"),
    ({"name": "static"}, "name"),
    ({"name": "_Bool"}, "name"),
    ({"name": "Paper_sim"}, "name"),
    ({"name": "PAPER"}, "name"),
    ({"name": "\u00e9t\u00e9"}, "name"),
    ({"name": "stdio"}, "name"),
    ({"name": ["a"]}, "name"),
    # --- bytes that are not TOML (or not a spec)
    (b"\xff\xfe\x00garbage", "spec"),
    (b"\x00\x01\x02", "spec"),
    (b"name = \n", "spec"),
    (b"[[[", "spec"),
    (b"name = 'a'\nname = 'b'\n", "name"),
    (b"name = 'unterminated\n", "spec"),
    (b"\xef\xbb\xbf" + _BASE_TOML.encode(), "spec"),
    (b"# " + b"x" * MAX_SPEC_BYTES + b"\n", "spec"),
    (b"a = [" * 5000, "spec"),
    (b"", "name"),
    (b"[plant]\nf = '0'\n[plant]\ng = '1'\n", "plant"),
    *ISSUE_13,
]


IDS = [f"{i}-{key[:40]}" for i, (_, key) in enumerate(BAD)]


@pytest.mark.parametrize("row, key", BAD, ids=IDS)
def test_bad_spec_names_key(row, key):
    with pytest.raises(SpecError) as exc:
        parse_spec(spec_bytes(row))
    assert exc.value.key == key, exc.value


@pytest.mark.parametrize("row, key", BAD, ids=IDS)
def test_bad_spec_cli(row, key, tmp_path, monkeypatch, capsys):
    """check and generate: exit 2, exactly one stderr line naming the key, nothing on stdout,
    no traceback, nothing written (no out dir, no staging dir, nothing in the working
    directory), nothing executed (no marker file)."""
    assert not os.path.exists(MARK)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    path = tmp_path / "spec.toml"
    path.write_bytes(spec_bytes(row))
    out = tmp_path / "out"
    for argv in (["check", str(path)], ["check", str(path), "--json"], ["generate", str(path), "--out", str(out)]):
        assert main(argv) == 2, argv
        cap = capsys.readouterr()
        assert cap.out == "", cap.out
        lines = cap.err.split("\n")
        assert len(lines) == 2 and lines[1] == "", cap.err  # exactly one line
        assert lines[0].startswith(f"designer: invalid spec: {key}: "), cap.err
        assert "Traceback" not in cap.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml", "work"], "something was written"
    assert not list(work.iterdir())
    assert not os.path.exists(MARK), "an injected payload was executed"


def test_table_size():
    """The issue asks for at least 30; every category it lists is in the table."""
    assert len(BAD) >= 150


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes, check",
    [
        ({"sample_time": 0.05}, "(k)"),  # Ts above the filter's forward-Euler bound
        ({"controller.p": 3, "controller.q": 3, "controller.rho": 2.0, "controller.filter.k": 0.1}, "(l)"),  # unstable
    ],
    ids=["euler_bound", "unstable"],
)
def test_check_error_is_exit1_not_2(changes, check, tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text(to_toml(make_spec(**changes)))
    out = tmp_path / "out"
    assert main(["check", str(path)]) == 1
    assert any(ln.startswith("  error") and check in ln for ln in capsys.readouterr().out.splitlines())
    assert main(["generate", str(path), "--out", str(out)]) == 1
    assert "nothing written" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


@pytest.mark.parametrize(
    "data, fragment",
    [
        (b"\xff\xfe\x00garbage", "not UTF-8"),
        (b"name = \n", "not valid TOML"),
        (b"[[[", "not valid TOML"),
        (b"name = 'a'\nname = 'b'\n", "not valid TOML"),
    ],
)
def test_not_toml(data, fragment, write_spec, capsys):
    path = write_spec(data)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1


def test_missing_file(capsys, tmp_path):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_nothing_executed():
    doc = make_spec(**{"plant.f": TOUCH})
    with pytest.raises(SpecError):
        parse_spec(to_toml(doc).encode())
    assert not os.path.exists(MARK)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_examples_load(path):
    spec = load_spec(path)
    assert spec.name == path.stem
    assert spec.law == tomllib.loads(path.read_text())["controller"]["law"]
    assert len(spec.sha256) == 64


def test_params_and_expressions():
    doc = make_spec(**{"plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
                       "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}})  # fmt: skip
    spec = parse_spec(to_toml(doc).encode())
    assert spec.plant.params == {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}
    assert spec.plant.g.is_positive  # positive params: the g != 0 check can prove it
