"""Property-based tests (issue 6, item 7), with hypothesis.

* random valid specs (every law; for NTSM+UDE odd p, q with 1 <= p/q <= 2, both filters, both
  estimators; random plant expressions from the whitelist; random actuator limits) -> build ->
  write -> ``verify`` passes: C, Python reference and the casadi model agree;
* random input sequences, including NaN, inf, huge, subnormal and signed-zero values and any
  ude_enable -> the compiled C and the Python reference agree bit for bit, and every output is
  finite (the fault guard);
* random bytes, random text and random TOML documents -> ``parse_spec`` returns a Spec or raises
  SpecError, never anything else.

Compile-heavy properties run few examples (deadline off).  In CI (CI=1) the examples are
derandomized, so a run is reproducible; locally they are fresh every run, and
DESIGNER_PROPERTY_SCALE=10 searches ten times as many.
"""

import math
import os

import numpy as np
import pytest
from hypothesis import assume, HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from conftest import make_spec, need_tool, to_toml
from designer.errors import SpecError
from designer.build import build
from designer.util.files import write_files
from designer.laws import LAWS
from designer.spec import parse_spec
from designer.verification import REL_BOUND, load_reference, open_controller, verify

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
#: DESIGNER_PROPERTY_SCALE=10 runs ten times the examples (a deeper, slower search)
SCALE = float(os.environ.get("DESIGNER_PROPERTY_SCALE", "1"))

#: compile-heavy: few examples, no shrinking (a shrink of a verify failure takes many minutes; the
#: failing spec is printed as drawn)
COMPILE = settings(max_examples=int(12 * SCALE), deadline=None, phases=[Phase.explicit, Phase.reuse, Phase.generate],
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                          HealthCheck.data_too_large])  # fmt: skip
FAST = settings(max_examples=int(300 * SCALE), deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------- valid specs
def _num(lo, hi):
    # a spec constant is 0 or 1e-300 <= |c| <= 1e300 (the documented range): subnormals are refused
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(
        lambda v: 0.0 if abs(v) < 1e-300 else float(f"{v:.6g}"))


ATOMS = ["x", "y", "a", "b", "sin(x)", "cos(y)", "atan(x*y)", "tanh(a*y)", "exp(sin(x))", "abs(x)",
         "sign(y)", "sqrt(1 + x**2)", "x**3", "y**2", "atan2(y, 1 + x**2)", "cosh(sin(y))"]  # fmt: skip
#: non-vanishing g (the checks prove g0 for these; positive params a, b)
G_FORMS = ["1", "b", "1/(b*a**2)", "2 + sin(x)", "1 + x**2", "exp(cos(y))", "b + abs(y)", "0.5"]


@st.composite
def plant(draw):
    terms = draw(st.lists(st.tuples(_num(-3, 3), st.sampled_from(ATOMS)), min_size=0, max_size=3))
    f = " + ".join(f"({c!r})*{a}" for c, a in terms) or "0"
    params = {"a": draw(_num(0.2, 2)), "b": draw(_num(0.2, 2))}
    return f, draw(st.sampled_from(G_FORMS)), params


@st.composite
def controller(draw):
    law = draw(st.sampled_from(sorted(LAWS)))
    if law == "custom":  # a law written in the spec: a surface, an integral state, a signed power
        r = draw(st.sampled_from(["1/2", "2/3", "1", "3/5"]))
        return {"law": "custom", "gains": {"lam": draw(_num(0.5, 5.0)), "rho": draw(_num(1.0, 50.0)),
                                           "ki": draw(_num(0.1, 2.0))},
                "states": {"z": {"rate": "sigma", "init": 0.0}},
                "signals": {"sigma": "e2 + lam*e1", "tau": f"-lam*e2 - rho*sig(sigma, {r}) - ki*z"}}  # fmt: skip
    if law == "ntsm_ude":
        q = draw(st.sampled_from([1, 3, 5, 7, 9, 11, 17, 19]))
        p = draw(st.sampled_from([n for n in range(q, 2 * q + 1) if n % 2 == 1]))
        order = draw(st.sampled_from([1, 2]))
        filt = {"order": order, "T": draw(_num(0.005, 0.05))}
        if order == 2:
            filt["k"] = draw(_num(0.5, 3.0))
        ctl = {"law": law, "p": p, "q": q, "rho": draw(_num(1.0, 100.0)), "filter": filt}
        if draw(st.booleans()):
            ctl["estimator"] = draw(st.sampled_from(["paper", "classical"]))
        return ctl
    ctl = {"law": law}
    for gain in LAWS[law].gains:  # the declared bounds: inside an interval, else a tenth to twice the default
        default = LAWS[law].defaults[gain.name]
        if gain.lo is not None and gain.hi is not None:
            margin = 0.1 * (gain.hi - gain.lo)
            lo, hi = gain.lo + margin, gain.hi - margin
        else:
            lo, hi = 0.1 * default, 2.0 * default
        ctl[gain.name] = draw(_num(lo, hi))
    return ctl


@st.composite
def valid_spec(draw):
    f, g, params = draw(plant())
    doc = make_spec(**{"name": "prop", "plant.f": f, "plant.g": g, "plant.params": params,
                       "controller": draw(controller())})  # fmt: skip
    if draw(st.booleans()):
        hi = draw(_num(1.0, 200.0))
        doc["actuator"] = {"u_min": -hi, "u_max": hi, "anti_windup": draw(st.booleans())}
    return to_toml(doc)


@pytest.mark.slow
@COMPILE
@given(text=valid_spec())
def test_random_valid_spec_generates_and_verifies(text, tmp_path_factory):
    """The code generation path only (checks off: a random design may be unstable, and the
    checks have their own tests); the closed-loop sequence stops where such a loop diverges."""
    need_tool("gcc")
    spec = parse_spec(text.encode())
    b = build(spec, run_check=False)
    out = write_files(b.files, tmp_path_factory.mktemp("prop") / spec.name)
    rep = verify(out)
    assert rep.max_cpy_rel <= REL_BOUND and not rep.mismatched_nonfinite, rep.format() + "\n" + text
    assert rep.max_cmodel_rel <= REL_BOUND, rep.format() + "\n" + text
    assert not rep.nonfinite, rep.format() + "\n" + text


#: found by the property above (reduced by hand) when verify compared the model over whole
#: sequences: legitimate rounding differences of a cancellation integrated through a state.  The
#: one-step, magnitude-scaled comparison of verify resolves them; kept as regressions.
FINDINGS = {
    # the paper estimator's anti-windup input v = rho*sigma - (applied u_n) is printed as
    # cse0 + cse1 + u_eq - u, where cse0 = rho*sigma and u_eq = -rho*sigma - ... cancel; at large
    # |e2| with the actuator saturated the C and the model round that cancellation differently,
    # and w_hat (small here: rho = 2) integrates the difference: 1.6e-11
    "paper_anti_windup": """\
name = "prop"
sample_time = 0.0001
[plant]
f = "1.48633*x + 0.0742188*abs(x)"
g = "1"
[controller]
law = "ntsm_ude"
p = 13
q = 7
rho = 2.0
[controller.filter]
order = 1
T = 0.03125
[actuator]
u_min = -1.0
u_max = 1.0
anti_windup = true
""",
    # FTSMC's w_hat = (z - z_f)/h: the difference of two states divided by h multiplies their
    # rounding differences by 1/h; with h = 0.001 (a tenth of Section V's) on the random sequence:
    # 1.1e-12 (3.2e-13 before the anti-windup commit)
    "ftsmc_small_h": """\
name = "prop"
sample_time = 0.0001
[plant]
f = "0"
g = "2 + sin(x)"
[controller]
law = "ftsmc"
mu = 1.0
alpha = 0.1
lam = 1.0
h = 0.001
""",
}



def _verify_text(text, tmp_path):
    need_tool("gcc")
    spec = parse_spec(text.encode())
    return verify(write_files(build(spec, run_check=False).files, tmp_path / spec.name))


@pytest.mark.slow
@pytest.mark.parametrize("finding", sorted(FINDINGS))
def test_former_finding_verifies(finding, tmp_path):
    rep = _verify_text(FINDINGS[finding], tmp_path)
    assert rep.max_cpy_rel == 0.0  # C and Python: identical
    assert rep.max_cmodel_rel <= REL_BOUND, rep.format()


# --------------------------------------------------------------------------- random inputs
SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300,
           1e308, -1e308, 1e154, 1.0, -1.0]  # fmt: skip
REAL = st.one_of(
    st.floats(-1e3, 1e3, allow_nan=False),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(SPECIAL),
)
ROW = st.tuples(REAL, REAL, REAL, REAL, REAL, st.integers(-(2**31), 2**31 - 1))


@pytest.fixture(scope="module", params=["paper_sim", "law_ntsm_ude_classical", "law_ftsmc", "law_cftc", "law_pid"])
def compiled(request, corpus, tmp_path_factory):
    need_tool("gcc")
    e = corpus(request.param)
    return open_controller(e.dir), load_reference(e.dir)


def _same(a, b):
    return (a == b and math.copysign(1.0, a) == math.copysign(1.0, b)) or (math.isnan(a) and math.isnan(b))


@settings(max_examples=int(60 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(ROW, min_size=1, max_size=40))
def test_random_inputs_c_equals_python(compiled, rows):
    cctl, ref = compiled
    cctl.reset()
    py = ref.Controller()
    for row in rows:
        c = cctl.step_row(row)
        p = list(py.step(*row[:5], ude_enable=row[5]))
        assert all(_same(float(x), float(y)) for x, y in zip(c, p)), (row, c, p)
        assert all(math.isfinite(v) for v in c), (row, c)  # the fault guard: outputs always finite
    assert np.isfinite([getattr(cctl.state, n) for n, _ in cctl.state._fields_]).all()


# --------------------------------------------------------------------------- the loader
def _only_spec_error(data: bytes):
    try:
        parse_spec(data)
    except SpecError as exc:
        assert "\n" not in exc.key and "\n" not in exc.message and exc.key
    # anything else propagates and fails the test


@FAST
@given(data=st.binary(max_size=4096))
def test_random_bytes(data):
    _only_spec_error(data)


TOKENS = ["[", "]", "[[", "]]", "=", '"', "'", '"""', ".", ",", "{", "}", "#", "\n", " ", "name", "plant", "f",
          "g", "params", "controller", "law", "p", "q", "rho", "filter", "order", "T", "k", "sample_time", "1e-4",
          "nan", "inf", "-inf", "0", "5", "3", "true", "1979-05-27", "x", "sin(x)", "ntsm_ude", "\\u0000", "\\",
          "actuator", "u_min", "simulation", "duration", "__import__", "é", "\t", "0x10", "1_000", "+"]  # fmt: skip


@FAST
@given(parts=st.lists(st.sampled_from(TOKENS) | st.text(max_size=5), max_size=80))
def test_random_tomlish_text(parts):
    _only_spec_error("".join(parts).encode("utf-8", "surrogatepass"))


TOML_SCALAR = st.one_of(
    st.integers(-(2**63), 2**63 - 1), st.floats(), st.booleans(), st.text(max_size=30),
    st.sampled_from(["0", "x", "sin(x)", "ntsm_ude", "float32", "paper", "1/0", "x**99"]),
)  # fmt: skip
TOML_VALUE = st.recursive(TOML_SCALAR, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
    st.sampled_from(["f", "g", "p", "q", "T", "k", "order", "law", "u_min", "u_max", "m", "zz"]), inner, max_size=3),
    max_leaves=8)  # fmt: skip
KEYS = ["name", "sample_time", "precision", "plant", "plant.f", "plant.g", "plant.params", "plant.params.m",
        "controller", "controller.law", "controller.p", "controller.q", "controller.rho", "controller.estimator",
        "controller.filter", "controller.filter.order", "controller.filter.T", "controller.filter.k", "actuator",
        "actuator.u_min", "limits", "limits.state_max", "check", "check.initial_errors", "simulation",
        "simulation.duration", "simulation.compare", "extra"]  # fmt: skip


@pytest.mark.slow
@FAST
@given(changes=st.dictionaries(st.sampled_from(KEYS), st.none() | TOML_VALUE, max_size=4))
def test_random_toml_documents(changes):
    try:
        doc = make_spec(**changes)
    except (AttributeError, TypeError):  # a change below a key another change made a scalar
        assume(False)  # counted by hypothesis as a filtered example, not a silent pass
    _only_spec_error(to_toml(doc).encode("utf-8", "surrogatepass"))
