"""The expression parser: a whitelist over Python's syntax tree, never eval."""

import math

import pytest
import sympy as sp

from designer.errors import SpecError
from designer.spec.expressions import MAX_CHARS, parse_expression

x, y, m = sp.symbols("x y m", real=True)
NAMES = {"x": x, "y": y, "m": m}


@pytest.mark.parametrize(
    "text, expected",
    [
        ("0", sp.Integer(0)),
        ("1", sp.Integer(1)),
        ("-9.81/2*sin(x) - 0.1*y", -sp.Float(9.81) / 2 * sp.sin(x) - sp.Float(0.1) * y),
        ("1/(m*2**2)", 1 / (4 * m)),
        ("x**2 + abs(y)", x**2 + sp.Abs(y)),
        ("sqrt(x**2 + 1) * exp(-y) + atan2(y, x)", sp.sqrt(x**2 + 1) * sp.exp(-y) + sp.atan2(y, x)),
        ("pi*x", sp.pi * x),
        ("sign(y)*cos(x)", sp.sign(y) * sp.cos(x)),
    ],
)
def test_valid_expressions(text, expected):
    assert sp.simplify(parse_expression(text, "plant.f", NAMES) - expected) == 0


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("__import__('os').system('touch /tmp/pwned')", "only plain math functions"),
        ("__import__('os')", "call of '__import__'"),
        ("x^2", "write ** instead"),
        ("x.__class__", "attribute access"),
        ("(lambda: 1)()", "only plain math functions"),
        ("[x for x in ()]", "ListComp"),
        ("z + 1", "unknown name 'z'"),
        ("sin", "must be called"),
        ("open('f')", "call of 'open'"),
        ("sin(x, y)", "takes 1 argument"),
        ("sin(x=1)", "positional"),
        ("x +", "syntax error"),
        ("x if y else 1", "IfExp"),
        ("x < y", "Compare"),
        ("'abc'", "not a real number"),
        ("True", "not a real number"),
        ("1j*x", "not a real number"),
        ('"; system("rm -rf /")', "syntax error"),
        ("x */ 1", "syntax error"),
        ("x\n+ 1", "non-printable"),
        ("x + \u00e9", "non-ASCII"),
        ("10**10**10", "exponent"),
        ("1/0", "not a finite number"),
        ("log(0)", "not a finite"),
        ("sqrt(-1)", "not a finite real"),
        ("1e400", "not finite"),
        ("x % 2", "operator Mod"),
        ("x[0]", "Subscript"),
        ("", "empty"),
    ],
)
def test_rejected_expressions(text, fragment):
    with pytest.raises(SpecError) as exc:
        parse_expression(text, "plant.f", NAMES)
    assert exc.value.key == "plant.f"
    assert fragment.lower() in exc.value.message.lower()
    assert "\n" not in exc.value.message


def test_size_limits():
    ok = "+".join(["x"] * 50)
    parse_expression(ok, "plant.g", NAMES)
    with pytest.raises(SpecError, match="characters"):
        parse_expression("x+" * (MAX_CHARS // 2) + "x", "plant.g", NAMES)
    with pytest.raises(SpecError, match="syntax nodes"):
        parse_expression("+".join(["x"] * 150), "plant.g", NAMES)
    assert parse_expression("(" * 60 + "x" + ")" * 60, "plant.g", NAMES) == x
    with pytest.raises(SpecError, match="syntax error"):
        parse_expression("(" * 300 + "x" + ")" * 300, "plant.g", NAMES)


def test_not_a_string():
    with pytest.raises(SpecError, match="must be a string"):
        parse_expression(3, "plant.f", NAMES)


def test_no_side_effect(tmp_path):
    marker = tmp_path / "pwned"
    with pytest.raises(SpecError):
        parse_expression(f"__import__('pathlib').Path('{marker}').touch()", "plant.f", NAMES)
    assert not marker.exists()


def test_large_literal_kept_finite():
    e = parse_expression("1e300*x", "plant.f", NAMES)
    assert math.isclose(float(e.coeff(x)), 1e300)
