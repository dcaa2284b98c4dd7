"""Spec loading: every malformed spec is one line naming the key, exit 2, nothing written."""

import pytest

from conftest import EXAMPLES, make_spec, to_toml
from designer.cli import main
from designer.errors import SpecError
from designer.spec import load_spec, parse_spec

MARK = "/tmp/designer_pwned_marker"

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
]


@pytest.mark.parametrize("changes, key", BAD, ids=[f"{k}-{i}" for i, (_, k) in enumerate(BAD)])
def test_bad_spec_names_key(changes, key):
    doc = make_spec(**changes)
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == key, exc.value


@pytest.mark.parametrize("changes, key", BAD[::5], ids=[k for _, k in BAD[::5]])
def test_bad_spec_cli_exit2_nothing_written(changes, key, write_spec, tmp_path, capsys):
    path = write_spec(make_spec(**changes))
    out = tmp_path / "out"
    for argv in (["check", str(path)], ["generate", str(path), "--out", str(out)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and key in err and "Traceback" not in err
    assert not out.exists()
    assert not list(tmp_path.glob(".out.*")), "no staging directory left behind"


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
    assert "cannot read" in capsys.readouterr().err


def test_nothing_executed():
    import os

    doc = make_spec(**{"plant.f": f"__import__('os').system('touch {MARK}')"})
    with pytest.raises(SpecError):
        parse_spec(to_toml(doc).encode())
    assert not os.path.exists(MARK)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_examples_load(path):
    spec = load_spec(path)
    assert spec.name == path.stem
    assert spec.law == "ntsm_ude"
    assert len(spec.sha256) == 64


def test_params_and_expressions():
    doc = make_spec(**{"plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
                       "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}})  # fmt: skip
    spec = parse_spec(to_toml(doc).encode())
    assert spec.plant.params == {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0}
    assert spec.plant.g.is_positive  # positive params: the g != 0 check can prove it
