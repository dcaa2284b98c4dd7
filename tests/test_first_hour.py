"""The bugs a first design hits (issue 14, item 5) that have no home elsewhere: [analysis]
defaults from the spec's own scenario, the compiler's whole message, a parameter named like a
gain."""

import math

import pytest
import sympy as sp

from conftest import make_spec, need_tool, to_toml
from designer.errors import DesignerError, SpecError
from designer.spec import parse_spec
from designer.spec.analysis import DEFAULT_FREQUENCY, MAX_FREQUENCIES, scenario_frequencies
from designer.util.cc import ERROR_LINES, compile_shared

T = sp.Symbol("t", real=True)


@pytest.mark.parametrize("text, freqs, amps", [
    ("0.5 + 0.5*sin(2*t) + 0.3*sin(5*t)", (2.0, 5.0), (0.5, 0.3)),  # the paper's (27)
    ("0.3*sin(3*t)", (3.0,), (0.3,)),
    ("2*cos(10*t + 1) - 0.5*sin(-10*t)", (10.0,), (2.5,)),           # one frequency, amplitudes added
    ("0.1*sin(t/2) + x*sin(4*t)", (0.5,), (0.1,)),                     # a state-dependent term is no test signal
])
def test_scenario_frequencies(text, freqs, amps):
    x = sp.Symbol("x", real=True)
    got = scenario_frequencies(sp.sympify(text, locals={"t": T, "x": x}), T, 1e-4)
    assert got[0] == pytest.approx(freqs) and got[1] == pytest.approx(amps)


def test_no_sinusoid_no_scenario_and_nyquist_respected():
    assert scenario_frequencies(sp.Integer(1), T, 1e-4) is None
    assert scenario_frequencies(sp.sin(T * 40000), T, 1e-4) is None  # above pi/Ts = 31416 rad/s
    many = sum(sp.Rational(k, 100) * sp.sin(k * T) for k in range(1, 30))
    f, a = scenario_frequencies(many, T, 1e-4)
    assert len(f) == MAX_FREQUENCIES and min(a) == pytest.approx((29 - MAX_FREQUENCIES + 1) / 100)


def test_analysis_defaults_follow_the_scenario():
    """Without [analysis] the test signals are the scenario's; [analysis] still overrides them,
    and a spec without a [simulation] keeps 1 rad/s at amplitude 1."""
    sim = {"duration": 1.0, "disturbance": "0.2*sin(7*t)"}
    spec = parse_spec(to_toml(make_spec(simulation=sim)).encode())
    assert spec.analysis.test_signals() == ([7.0], [0.2])
    spec = parse_spec(to_toml(make_spec(simulation=sim, analysis={"disturbance_frequencies": [3.0]})).encode())
    assert spec.analysis.test_signals() == ([3.0], [1.0])
    spec = parse_spec(to_toml(make_spec()).encode())
    assert spec.analysis.test_signals() == ([DEFAULT_FREQUENCY], [1.0])


def test_failed_build_shows_the_compiler_message():
    """The first ERROR_LINES lines of the compiler's output, not its first line only."""
    need_tool("gcc")
    body = "\n".join(f"int f{i}(void) {{ return undefined_{i}; }}" for i in range(60))
    with pytest.raises(DesignerError) as exc:
        compile_shared({"bad.c": body}, "bad.c", libname="libbad", cache=False)
    text = str(exc.value)
    assert "undefined_0" in text and "undefined_5" in text  # more than the first error
    assert len(text.splitlines()) <= ERROR_LINES + 2 and "more lines" in text


def test_parameter_named_like_a_gain_says_how_to_rename():
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(make_spec(**{"plant.params": {"k": 2.0}, "plant.f": "-k*x"})).encode())
    assert exc.value.key == "plant.params.k" and "rename" in str(exc.value) and "k_p" in str(exc.value)
