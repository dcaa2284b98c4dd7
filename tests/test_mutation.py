"""Mutation testing of the generated C (issue 13, class 5): every branch of the generated step --
state clamps, state_max and input_max, the fault guard and its codes, the held u, saturation,
anti-windup, the cube root's scaling branches, sig()/sign(), the differentiator, the constants,
the operators -- is mutated in ``<name>.c`` and verify's comparison must fail on each mutant.

The seam: :func:`designer.verification.load_generated` checks a freshly generated directory (hashes,
regeneration from the spec), and the mutant replaces only the verified C text of the resulting
:class:`~designer.verification.Generated` before :func:`designer.verification.host.verify_host` compiles and
drives it -- so the mutant meets exactly the sequences, comparisons and criteria of ``designer
verify``, and the hash check (which would refuse the mutant in a directory, see
tests/test_integrity.py) is neither bypassed in the product nor weakened.

Each mutant is an exact substring or regex replacement that must match (a mutant that no longer
applies, because the generated code changed, fails the test rather than passing vacuously) and
must compile under the strict flags (a compile error is not a kill).  An unmutated copy of each
design must pass (so a kill is the mutant's doing).  Equivalent mutants are not listed: removing
the clamp of the differentiator's first-sample flag (its next value is the constant 0), or moving
the cube root's large-argument threshold within the range where the unscaled iteration cannot
overflow (2^1000 to ~6e307: scaling by 2^-999 and 2^333 is exact there, so both paths give the
same bits).

The sequences, the Python reference's runs and the casadi model do not depend on the C: they are
computed once per design and reused for its mutants (memoised below, keyed by the very objects
verify passes), so each mutant costs its compilation, its C run and the comparison.
"""

from __future__ import annotations

import dataclasses
import math
import re

import pytest
from conftest import EXAMPLES, make_spec, need_tool, to_toml

from designer.build import build
from designer.errors import DesignerError
from designer.laws import LAWS
from designer.spec import load_spec, parse_spec
from designer.util.files import write_files
from designer.verification import load_generated
from designer.verification.host import verify_host

#: compiles, cross-builds or runs whole commands: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

#: Ts = 1e-4 with its last digit changed: the next double above (1 ulp)
TS_NEXT = repr(math.nextafter(1e-4, 1.0))
assert TS_NEXT != repr(1e-4) and float(TS_NEXT) != 1e-4


def _ftsmc_sat_spec():
    """The ftsmc law with actuator limits: its disturbance estimator integrates the applied
    (saturated) u, not u_raw -- the anti-windup of an integrating estimator."""
    ctl = {"law": "ftsmc", **LAWS["ftsmc"].defaults}
    doc = make_spec(name="t_ftsmc_sat", controller=ctl, actuator={"u_min": -20.0, "u_max": 20.0})
    return parse_spec(to_toml(doc).encode())


SPECS = {
    "paper_sim": lambda: load_spec(EXAMPLES / "paper_sim.toml"),  # NTSM+UDE: cbrt, saturation, anti-windup
    "pneumatic_rig": lambda: load_spec(EXAMPLES / "pneumatic_rig.toml"),  # differentiator, sig/sign, [io]
    "super_twisting": lambda: load_spec(EXAMPLES / "super_twisting.toml"),  # custom law: sig, a state, saturation
    "t_ftsmc_sat": _ftsmc_sat_spec,  # ftsmc: sig, an estimator integrating the applied u, saturation
}


def _m(desc, old, new, regex=False):
    return (desc, old, new, regex)


# the guard and the held u are printed alike for every design: {N} is the design's name
_GUARD = [
    _m("NaN/inf test of the input x removed (a NaN x passes the range test)",
       "(fabs(in->x) <= state->input_max)", "!(fabs(in->x) > state->input_max)"),
    _m("input guard of xd_ddot: <= input_max -> < input_max", "(fabs(in->xd_ddot) <= state->input_max)",
       "(fabs(in->xd_ddot) < state->input_max)"),
    _m("input guard of xd: a literal 1e4 for input_max", "(fabs(in->xd) <= state->input_max)",
       "(fabs(in->xd) <= 1e4)"),
    _m("input_max in params_default 1e3 -> 1e4", "params->input_max = 1000.0;", "params->input_max = 10000.0;"),
    # the step's guard (0.0*u + ...): params_check's finiteness tests are written alike (0.0*params->...)
    _m("numeric fault guard (NaN of the intermediates) removed", r"\(\(0\.0\*(?!params->)[^=]*\) == 0\.0\)", "(1)",
       True),
    _m("numeric fault guard inverted", "== 0.0) ? 0.0 : 2.0)", "!= 0.0) ? 0.0 : 2.0)"),
    _m("fault codes 1 <-> 2 swapped", "? 0.0 : 2.0) : 1.0)", "? 0.0 : 1.0) : 2.0)"),
    _m("u_last hold on a fault removed (u = 0 instead)", "out->u = state->u_last;", "out->u = 0.0;"),
    _m("u_last not updated on a good sample", "        state->u_last = u;\n", ""),
    _m("state_max in params_default 1e6 -> 1e3", "params->state_max = 1000000.0;", "params->state_max = 1000.0;"),
    _m("-state_max (the clamps' lower bound) -> -1e3", r"(state->pre\d+) = -params->state_max;", r"\1 = -1000.0;",
       True),
    _m("Ts in params_default changed in its last digit", "params->Ts = 0.0001;", f"params->Ts = {TS_NEXT};"),
]


#: the guard mutants every other design gets too
_GUARD_CORE = [_GUARD[0], _GUARD[4], _GUARD[6], _GUARD[7], _GUARD[10]]


def _clamp_removed(name, state):
    return _m(f"state clamp of {state} removed", re.escape(f"{name}_clamp({state}_euler, ") + r"[^;]*\);",
              f"{state}_euler;", True)


def _clamp_bound(name, state):
    return _m(f"state_max of {state}'s clamp -> literal 1e3",
              re.escape(f"{name}_clamp({state}_euler, ") + r"(state->pre\d+), state->state_max\)",
              f"{name}_clamp({state}_euler, \\1, 1000.0)", True)


_SAT = [
    _m("saturation removed", re.compile(r"const double u = (\w+)_clamp\(u_raw, state->u_min, state->u_max\);"),
       "const double u = u_raw;", True),
    _m("saturation upper bound u_max -> 101 (literal)", "(u_raw, state->u_min, state->u_max)",
       "(u_raw, state->u_min, 101.0)"),
    _m("saturation lower bound u_min -> -99 (literal)", "(u_raw, state->u_min, state->u_max)",
       "(u_raw, -99.0, state->u_max)"),
    _m("u_max in params_default changed", "params->u_max = ", "params->u_max = 1.0e-9 + "),
]

_CBRT = [
    _m("cube root: large-argument branch never taken (y^3 overflows above ~6e307)",
       "} else if (x > 1.0715086071862673e+301) {", "} else if (x > 1.7976931348623157e+308) {"),
    _m("cube root: large-argument scale factor wrong", "s = 1.7498005798264095e+100;", "s = 1.7498005798264095e+99;"),
    _m("cube root: large-argument pre-scaling wrong", "x *= 1.8665272370064378e-301;", "x *= 1.8665272370064378e-300;"),
    _m("cube root: small-argument branch never taken", "if (x < 9.332636185032189e-302) {", "if (x < 0.0) {"),
    _m("cube root: small-argument scale factor wrong", "s = 5.714936956411375e-101;", "s = 5.714936956411375e-100;"),
    _m("cube root: last Newton step sign", "y = (y - (((yy * y) - x)", "y = (y + (((yy * y) - x)"),
]

_SIG = [
    _m("sig(): sign branch broken (|v|^a for v < 0)", "return (v < 0.0) ? -pow(-v, a) : pow(v, a);",
       "return (v < 0.0) ? pow(-v, a) : pow(v, a);"),
    _m("sig(): branch boundary v < 0 -> v <= 0 (-0 at 0)", "return (v < 0.0) ? -pow(-v, a) : pow(v, a);",
       "return (v <= 0.0) ? -pow(-v, a) : pow(v, a);"),
]
def _lone_root(v: str) -> list:
    """The mutants of a lone signed square root sign(v)|v|^(1/2) (a sqrt with its sign, not sig())."""
    return [
        _m(f"sign branch of |{v}|^(1/2) removed", f"((-{v} > 0.0) ? -sqrt_{v}_1_2 : sqrt_{v}_1_2)", f"(sqrt_{v}_1_2)"),
        _m(f"|{v}| -> {v} under the square root (NaN for v < 0)", f"fabs({v}); /* |{v}| */", f"{v}; /* |{v}| */"),
    ]


_SIGN = [
    _m("sign(): zero/NaN branch returns 0 (a NaN is lost)", "((v < 0.0) ? -1.0 : v)", "((v < 0.0) ? -1.0 : 0.0)"),
    _m("sign(): positive branch returns 0.5", "return (v > 0.0) ? 1.0 :", "return (v > 0.0) ? 0.5 :"),
]


def mutants(key: str, name: str) -> list:
    """(description, old, new, regex) for the design ``key`` (C name ``name``)."""
    if key == "paper_sim":
        return [
            *(_clamp_removed(name, s) for s in ("zf0", "zf1")),
            _clamp_bound(name, "zf1"),
            *_GUARD, *_SAT, *_CBRT,
            _m("anti-windup removed: the estimator fed with u_raw instead of the applied u",
               "const double v = cse0 + in->xd_ddot - u;", "const double v = cse0 + in->xd_ddot - u_raw;"),
            _m("Ts in zf0's Euler step changed in its last digit", "state->zf1*state->Ts", f"state->zf1*{TS_NEXT}"),
            _m("operator + -> - in tau", "const double tau = u_eq + u_n;", "const double tau = u_eq - u_n;"),
            _m("operator + -> - in zf0's Euler step", "state->zf0 + state->zf1*state->Ts",
               "state->zf0 - state->zf1*state->Ts"),
            _m("sign branch of e2^(1/3) removed", "((-e2 > 0.0) ? -cbrt_e2 : cbrt_e2)", "(cbrt_e2)"),
            _m("ude_enable switch inverted", "((in->ude_enable != 0) ? -w_hat : 0.0)",
               "((in->ude_enable == 0) ? -w_hat : 0.0)"),
        ]
    if key == "pneumatic_rig":
        return [
            *(_clamp_removed(name, s) for s in ("zd0", "zd1", "zf0", "zf1")),
            _clamp_bound(name, "zd1"),
            *_GUARD_CORE, *_lone_root("zd_err"), *_SIGN,
            _m("differentiator: first sample does not start at x", "((state->zd_first != 0.0) ? in->x :",
               "((state->zd_first != 0.0) ? 0.0 :"),
            _m("differentiator: first-sample flag never cleared", "const double zd_first_euler = 0.0;",
               "const double zd_first_euler = state->zd_first;"),
            _m("differentiator: error sign", "state->zd0 - in->x);", "in->x - state->zd0);"),
            _m("differentiator: exponent 1/2 -> 1/3", "sqrt(abs_zd_err_1_2)", "cbrt(abs_zd_err_1_2)"),
            _m("differentiator: L in params_default changed in its last digit", "params->dif_L = 20.0;",
               f"params->dif_L = {math.nextafter(20.0, 21.0)!r};"),
            _m("Ts in zd0's Euler step changed in its last digit", "state->zd0 + state->Ts*(",
               f"state->zd0 + {TS_NEXT}*("),
            _m("operator + -> - in zd0's Euler step", "state->zd0 + state->Ts*(", "state->zd0 - state->Ts*("),
            _m("u_eq's e2 = 0 branch: pow_e2 > 0 -> >= 0 (0/0)", "((pow_e2 > 0.0) ? e2/pow_e2 : 0.0)",
               "((pow_e2 >= 0.0) ? e2/pow_e2 : 0.0)"),
            _m("sliding variable's power 2/17 -> 2/19", "pow(abs_e2, (2.0/17.0))", "pow(abs_e2, (2.0/19.0))"),
        ]
    if key == "super_twisting":
        return [
            _clamp_removed(name, "nu"), _clamp_bound(name, "nu"),
            *_GUARD_CORE, *_SAT[:2], _lone_root("sigma")[0], _SIGN[1],
            _m("integral term's sign(sigma) -> sign(-sigma)", f"{name}_sign(sigma)", f"{name}_sign(-sigma)"),
            _m("operator + -> - in tau", "const double tau = state->nu + ", "const double tau = -state->nu + "),
        ]
    if key == "t_ftsmc_sat":
        return [
            *(_clamp_removed(name, st) for st in ("zi", "zd")), _clamp_bound(name, "zd"),
            *_GUARD_CORE, *_SAT[:2], _SIG[0],
            _m("anti-windup removed: the estimator integrates u_raw instead of the applied u",
               "state->zi + u*state->Ts", "state->zi + u_raw*state->Ts"),
            _m("Ts in zi's Euler step changed in its last digit", "state->zi + u*state->Ts",
               f"state->zi + u*{TS_NEXT}"),
            _m("operator - -> + in the estimator's z = y - zi", "const double z = in->y - state->zi;",
               "const double z = in->y + state->zi;"),
            _m("ude_enable switch inverted", "((in->ude_enable != 0) ? -w_hat : 0.0)",
               "((in->ude_enable == 0) ? -w_hat : 0.0)"),
            _m("exponent alpha of sig(e2, alpha) -> alpha/(2-alpha) (precomputed)",
               f"{name}_sig(e2, state->alpha)", f"{name}_sig(e2, state->pre1)"),
        ]
    raise KeyError(key)


def apply(text: str, old, new, regex: bool) -> str:
    """``text`` with the mutation applied; it must match."""
    if regex:
        pat = old if isinstance(old, re.Pattern) else re.compile(old)
        out, n = pat.subn(new, text, count=1)
    else:
        n = text.count(old)
        out = text.replace(old, new, 1)
    assert n >= 1, f"the mutation {old!r} does not apply to the generated code"
    assert out != text
    return out


@pytest.fixture(scope="module")
def reuse_c_independent():
    """Memoise verify's C-independent work per design (module docstring): the same inputs give
    the same sequences, reference runs and model evaluations, so the comparison is unchanged."""
    from designer.verification import compare as cmp
    from designer.verification import host

    memo = {}

    def cached(fn, key_of):
        def wrapper(*args, **kw):
            key = (fn.__name__, *key_of(*args, **kw))
            if key not in memo:
                memo[key] = (fn(*args, **kw), args)  # args kept alive: their ids stay unique
            return memo[key][0]

        return wrapper

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(host, "verify_sequences", cached(host.verify_sequences, lambda m, r: (id(m), id(r))))
        mp.setattr(cmp, "model_function", cached(cmp.model_function, lambda m, **kw: (id(m), tuple(kw.items()))))
        mp.setattr(cmp, "run_python_states", cached(cmp.run_python_states,
                                                    lambda r, i, n, s=None: (id(r), id(i), tuple(n), id(s))))
        mp.setattr(cmp, "model_per_step", cached(cmp.model_per_step, lambda f, s, i: (id(f), id(s), id(i))))
        yield


@pytest.fixture(scope="module")
def generated(tmp_path_factory, reuse_c_independent):
    """key -> the checked Generated of a freshly written directory (no checks run: the mutants
    test verify's sequences, not the design)."""
    need_tool("gcc")
    cache = {}

    def get(key):
        if key not in cache:
            spec = SPECS[key]()
            d = write_files(build(spec, run_check=False).files, tmp_path_factory.mktemp("mut") / spec.name)
            cache[key] = load_generated(d)
        return cache[key]

    return get


def _run_mutant(gen, c_name, mutated):
    mgen = dataclasses.replace(gen, files={**gen.files, c_name: mutated.encode("utf-8")})
    try:
        return verify_host(mgen)
    except DesignerError as exc:  # a mutant must be a valid program: a compile error is not a kill
        pytest.fail(f"the mutant does not compile: {str(exc)[:400]}")


@pytest.mark.parametrize("key", list(SPECS))
def test_mutants_are_killed(generated, key):
    gen = generated(key)
    name = gen.spec.name
    c_name = f"{name}.c"
    base = verify_host(gen)
    assert base.ok, base.format()  # the unmutated design passes: a kill is the mutant's doing
    text = gen.text(c_name)
    survivors = []
    for desc, old, new, regex in mutants(key, name):
        rep = _run_mutant(gen, c_name, apply(text, old, new, regex))
        if rep.ok:
            survivors.append(desc)
    assert not survivors, f"{key}: surviving mutants: {survivors}"


def test_mutant_list_covers_the_required_classes():
    """The mutant list names every class the issue requires, for every design it applies to."""
    required = ["state clamp", "state_max", "input_max", "NaN", "fault codes", "saturation", "anti-windup",
                "cube root: large-argument", "sig(): sign branch", "last digit", "operator + -> -", "u_last hold"]
    descs = [d for key in SPECS for d, *_ in mutants(key, "x")]
    for word in required:
        assert any(word in d for d in descs), word
    assert len(descs) >= 70
