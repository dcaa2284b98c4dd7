"""Every value that can change at run time is held to the spec's rules (issue 23, item 5).

Through the C API (ctypes): ``<name>_retune`` refuses a NaN limit, limits out of order, a gain
outside its law's bounds, a changed Ts ... with the number of the refused field, changes nothing
(the state's bytes are the same) and the step keeps the old limits with fault 0; ``<name>_init``
with such parameters makes every step a fault ``FAULT_CONFIG``.  The Python reference does the
same.  The rules are the spec reader's: for each parameter whose rule the spec states, the C's
``<name>_params_check`` accepts a value exactly when the spec reader accepts it in the TOML.
Through FMI (FMPy, real FMUs): the setters return an error for such a value and keep the old one.
"""

from __future__ import annotations

import copy
import math
import tomllib

import pytest
from conftest import EXAMPLES, need_tool, one_worker

from designer.build import build
from designer.cli import main
from designer.errors import SpecError
from designer.laws import LAWS
from designer.laws.base import GAIN_MAX, GAIN_MIN
from designer.spec import load_spec, parse_spec
from designer.symbolic.names import FAULT_CONFIG
from designer.util.files import write_files
from designer.util.toml_write import dumps
from designer.verification import load_generated, open_controller

try:
    from fmpy.fmi1 import FMICallException
except ImportError:
    FMICallException = None

NAN, INF = math.nan, math.inf
#: a row whose error saturates the actuator in both directions' tests (e1 = +-50)
SATURATING = ((50.0, 0.0, 0.0, 0.0, 0.0, 1), (-50.0, 0.0, 0.0, 0.0, 0.0, 1))


@pytest.fixture(scope="module")
def gen_dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp("rules")
    out = {}
    for name in ("paper_sim", "custom_fosm", "pendulum"):
        b = build(load_spec(EXAMPLES / f"{name}.toml"), run_check=False)
        out[name] = write_files(b.files, root / name)
    return out


def _number(gen, pname) -> int:
    """The field's number as the header lists it (1: the first field of <name>_params_t)."""
    return [p.name for p in gen.ir.params].index(pname) + 1


def _bad_changes(gen, lo, hi):
    """(parameter, value, the field retune must name): each a value the spec refuses, for a
    controller running with the limits [lo, hi]."""
    d = {p.name: float(p.value) for p in gen.ir.params}
    gain = next(g.name for g in LAWS[gen.spec.law].gains) if gen.spec.law != "custom" else "rho"
    return [("u_max", NAN, "u_max"), ("u_min", NAN, "u_min"), ("u_max", lo - 1.0, "u_max"),
            ("u_min", hi + 1.0, "u_max"), ("u_max", INF, "u_max"), (gain, -d[gain], gain),
            (gain, NAN, gain), (gain, 10 * GAIN_MAX, gain), ("Ts", 2 * d["Ts"], "Ts"), ("state_max", 0.0, "state_max"),
            ("input_max", -1.0, "input_max")]  # fmt: skip


@one_worker("gen_dirs")
@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_sim", "custom_fosm", "pendulum"])
def test_retune_refuses_a_value_the_spec_refuses_and_keeps_the_old_one(name, gen_dirs):
    need_tool("gcc")
    gen = load_generated(gen_dirs[name])
    c = open_controller(gen_dirs[name])
    lo, hi = -1.0, 1.0  # limits every example's u saturates at for e1 = +-50
    c.params.u_min, c.params.u_max = lo, hi
    for pname, value, field in _bad_changes(gen, lo, hi):
        c.reset()
        c.step_row((0.1, 0.0, 0.0, 0.0, 0.0, 1))
        before = bytes(c.state)
        old = getattr(c.params, pname)
        setattr(c.params, pname, value)
        assert c.retune() == _number(gen, field), (pname, value)
        assert bytes(c.state) == before, (pname, value)  # nothing changed
        ref = gen.reference.Controller(u_min=lo, u_max=hi)
        ref.step(0.1, 0.0, 0.0, 0.0, 0.0, ude_enable=1)
        setattr(ref.params, pname, value)
        assert ref.retune() == _number(gen, field), (pname, value)
        for row in SATURATING:  # the old limits, fault 0, in the C and in the reference
            out = dict(zip(c.outputs, c.step_row(row)))
            want = ref.step(*row[:5], ude_enable=row[5])
            assert out["fault"] == 0 and lo <= out["u"] <= hi and out["u"] in (lo, hi), (pname, value, out)
            assert out["u"] == want.u and want.fault == 0
        setattr(c.params, pname, old)
        assert c.retune() == 0  # the old value back: accepted again


@one_worker("gen_dirs")
@pytest.mark.slow
def test_init_with_refused_parameters_faults_every_step_and_a_good_retune_recovers(gen_dirs):
    need_tool("gcc")
    gen = load_generated(gen_dirs["paper_sim"])
    c = open_controller(gen_dirs["paper_sim"])
    c.params.u_max = NAN
    c.reset()
    ref = gen.reference.Controller(u_max=NAN)
    for row in ((0.1, 0.0, 0.0, 0.0, 0.0, 1), *SATURATING):
        out = dict(zip(c.outputs, c.step_row(row)))
        want = ref.step(*row[:5], ude_enable=row[5])
        assert out["fault"] == FAULT_CONFIG == want.fault and out["u"] == 0.0 == want.u
    c.params.u_max = 10.0
    assert c.retune() == 0
    out = dict(zip(c.outputs, c.step_row(SATURATING[1])))  # e1 = -50: u above the new u_max
    assert out["fault"] == 0 and out["u"] == 10.0


def _key_path(spec, pname):
    """Where the parameter sits in the TOML, for the parameters whose rule the spec reader states."""
    law = LAWS[spec.law]
    if pname in law.gain_names:
        return law.key_path(pname)
    if pname in ("u_min", "u_max"):
        return ("actuator", pname)
    if pname in ("state_max", "input_max"):
        return ("limits", pname)
    if pname.startswith("dif_"):
        return ("differentiator", pname[4:])
    return None


def _edited(source: str, path, value) -> bytes:
    doc = copy.deepcopy(tomllib.loads(source))
    d = doc
    for k in path[:-1]:
        d = d.setdefault(k, {})
    d[path[-1]] = value
    return dumps(doc).encode()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_sim", "pneumatic_rig", "super_twisting"])
def test_the_c_rules_are_the_spec_readers(name, tmp_path):
    """For every parameter whose rule the spec states, over values at and beyond its bounds: the
    generated check accepts a value exactly when the spec reader accepts it in the TOML."""
    need_tool("gcc")
    spec = load_spec(EXAMPLES / f"{name}.toml")
    b = build(spec, run_check=False)
    c = open_controller(write_files(b.files, tmp_path / name))
    tried = 0
    for p in b.ir.params:
        path = _key_path(spec, p.name)
        if path is None:
            continue
        v = float(p.value)
        cands = {v * 1.01, v * 0.99, -v, 0.0, NAN, INF, -INF}
        if p.name in LAWS[spec.law].gain_names or p.name.startswith("dif_"):  # bounded like a gain
            cands |= {math.copysign(GAIN_MAX * 10, v), math.copysign(GAIN_MIN / 10, v), GAIN_MAX, GAIN_MIN}
        if p.name in LAWS[spec.law].gain_names:
            g = next(g for g in LAWS[spec.law].gains if g.name == p.name)
            cands |= {x for x in (g.lo, g.hi) if x is not None}
        for value in sorted(cands, key=repr):
            try:
                parse_spec(_edited(spec.source, path, value))
                spec_ok = True
            except SpecError:
                spec_ok = False
            setattr(c.params, p.name, value)
            c_ok = c.params_check() == 0
            setattr(c.params, p.name, v)
            assert c_ok == spec_ok, f"{p.name} = {value!r}: the spec {'accepts' if spec_ok else 'refuses'} it"
            tried += 1
    assert tried >= 20


# --------------------------------------------------------------------------- FMI
@pytest.fixture(scope="module")
def fmus(gen_dirs, tmp_path_factory):
    if FMICallException is None:
        pytest.skip("fmpy not installed (pip install '.[test]')")
    need_tool("gcc")
    root = tmp_path_factory.mktemp("fmus")
    out = {}
    for fmi in (2, 3):
        out[fmi] = root / f"paper_sim_{fmi}.fmu"
        assert main(["export", "fmu", str(gen_dirs["paper_sim"]), "--fmi", str(fmi), "--out", str(out[fmi])]) == 0
    return out


@one_worker("gen_dirs")
@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_fmi_setters_refuse_a_value_the_spec_refuses(fmi, fmus, gen_dirs):
    from test_fmu import Slave

    gen = load_generated(gen_dirs["paper_sim"])
    d = {p.name: float(p.value) for p in gen.ir.params}
    s = Slave(fmus[fmi])
    vr = s.vr
    with pytest.raises(FMICallException):  # before the run: held to the rules at once
        s.set_real([vr["u_max"]], [NAN])
    assert s.get_real([vr["u_max"]]) == [d["u_max"]]
    s.start()
    real_in = [vr[n] for n in ("x", "y", "xd", "xd_dot", "xd_ddot")]

    def sample(row):
        s.set_real(real_in, list(row[:5]))
        s.step(gen.spec.sample_time)
        return s.get_real([vr["u"]])[0], s.get_int([vr["fault"]])[0]

    for changes in ({"u_max": NAN}, {"u_min": NAN}, {"u_max": d["u_min"] - 1.0}, {"rho": -1.0}, {"k": INF},
                    {"u_min": 0.0, "u_max": -1.0}):  # fmt: skip
        with pytest.raises(FMICallException):
            s.set_real([vr[n] for n in changes], list(changes.values()))
        assert s.get_real([vr[n] for n in changes]) == [d[n] for n in changes]  # the old values kept
        for row in SATURATING:
            u, fault = sample(row)
            assert fault == 0 and u in (d["u_min"], d["u_max"]), (changes, u, fault)
    # two limits moved together past each other's old value: valid as a whole, accepted in one call
    s.set_real([vr["u_min"], vr["u_max"]], [d["u_max"] + 1.0, d["u_max"] + 2.0])
    assert sample(SATURATING[1]) == (d["u_max"] + 2.0, 0)  # e1 = -50: u at the new u_max
    s.close()
