"""The lowering's cheap evaluations: one root per signed base, parameter-only values hoisted."""

import math
import random
import re
import subprocess

import pytest

from conftest import EXAMPLES, make_spec, need_tool, to_toml
from designer.build import build
from designer.util.files import write_files
from designer.spec import load_spec, parse_spec
from designer.verification import load_reference, open_controller
from designer.util.cc import flags


def _ulps(got, want):
    return abs(got - want) / math.ulp(want) if want else abs(got)


def test_python_cube_root_within_3_ulp(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    ref = load_reference(write_files(build(spec, run_check=False).files, tmp_path / "g"))
    rng = random.Random(7)
    xs = [10 ** rng.uniform(-320, 308) for _ in range(20000)]
    xs += [5e-324, 1e-310, 2.2250738585072014e-308, 1.7976931348623157e308, 1.0, 0.125, 8.0, 27.0, 1e-300]
    assert max(_ulps(ref._cbrt(x), math.cbrt(x)) for x in xs) <= 3.0
    assert ref._cbrt(0.0) == 0.0 and ref._cbrt(8.0) == 2.0 and ref._cbrt(27.0) == 3.0
    assert math.isnan(ref._cbrt(math.nan))


@pytest.mark.slow
def test_c_cube_root_is_the_python_one(tmp_path):
    """The C helper, operation for operation the Python one: bit-identical (through the step)."""
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    b = build(spec)
    out = write_files(b.files, tmp_path / "g")
    ref = load_reference(out)
    c = open_controller(out)
    rng = random.Random(3)
    for _ in range(3000):
        e2 = rng.choice([-1, 1]) * 10 ** rng.uniform(-310, 3)
        c.reset()
        co = dict(zip(c.outputs, c.step_row((0.0, e2, 0.0, 0.0, 0.0, 1))))
        po = ref.Controller().step(0.0, e2, 0.0, 0.0, 0.0)
        assert co["sigma"] == po.sigma and co["u_eq"] == po.u_eq


@pytest.mark.parametrize(
    "path, roots, pows",
    [("paper_sim", 1, 0), ("pendulum", 1, 0), ("pneumatic_rig", 0, 1)],
)
def test_one_transcendental_per_step(path, roots, pows):
    spec = load_spec(EXAMPLES / f"{path}.toml")
    src = build(spec, run_check=False).files[f"{spec.name}.c"]
    step = src[src.index(f"void {spec.name}_step("):]
    assert len(re.findall(rf"{spec.name}_cbrt\(", step)) == roots  # p/q = 5/3: one cube root
    assert len(re.findall(r"\bpow\(", step)) == pows  # 19/17: one pow for |e2|^(2/17)


def test_ntsmc_one_pow():
    doc = make_spec(**{"name": "n", "controller": {"law": "ntsmc", "rho": 2.0, "beta": 1.1}})
    spec = parse_spec(to_toml(doc).encode())
    src = build(spec, run_check=False).files["n.c"]
    step = src[src.index("void n_step("):]
    assert len(re.findall(r"\bpow\(", step)) == 1  # e2^beta and e2^(2-beta) from |e2|^(beta-1)


def test_parameter_only_values_are_hoisted_and_retuned(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec, run_check=False).files, tmp_path / "g")
    src = (out / "paper_sim.c").read_text()
    step = src[src.index("void paper_sim_step("):]
    assert "params->T;" not in step and "params->T)" not in step and "params->T*" not in step  # Ts/T^2 ...
    ref = load_reference(out)
    a = ref.Controller()
    a.params.T = 0.02
    a.retune()
    b = ref.Controller(T=0.02)  # built with the new T from the start
    for k in range(500):
        row = (0.3 * math.sin(k * 1e-2), 0.05, 0.0, 0.0, 0.0)
        assert a.step(*row) == b.step(*row)


def test_cube_root_is_the_generated_helper_not_libm(tmp_path):
    """libm's cbrt and pow differ between C libraries in the last bit; the cube root of the
    step is the generated helper, so host and targets agree bit for bit."""
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec, run_check=False).files, tmp_path / "g")
    res = subprocess.run(["gcc", *flags("opt", "exact"), "-S", "-o", "-", str(out / "paper_sim.c")],
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert "call\tpow" not in res.stdout and "call\tcbrt" not in res.stdout  # no libm root in the step


def test_the_lowered_rows_are_records_read_by_attribute():
    """The IR's rows are typed records: every field by name, no positional unpacking (a row grown by
    a field cannot silently shift another), and each the model's own value."""
    from designer.ir import InputField, OutputField, ParamField, StateField
    from designer.lowering import lower
    from designer.model import build_model, discrete_system

    spec = load_spec(EXAMPLES / "paper_sim.toml")
    model = build_model(spec)
    ir, ds = lower(model), discrete_system(model)
    assert all(type(r) is ParamField for r in ir.params) and all(type(r) is InputField for r in ir.inputs)
    assert all(type(r) is StateField for r in ir.states) and all(type(r) is OutputField for r in ir.outputs)
    assert [(p.name, p.value, p.doc) for p in ir.params] == [(p.name, p.value, p.doc) for p in model.params]
    assert [(i.name, i.ctype) for i in ir.inputs] == [(i.name, i.ctype) for i in model.inputs]
    assert [st.name for st in ir.states] == [st.name for st in ds.states]
    assert [o.name for o in ir.outputs] == [*model.outputs, "fault"] == [o.name for o in ds.outputs]
    assert {u.state for u in ir.updates} == {st.name for st in ds.states}
    assert ir.guard.fault == ds.fault and ir.guard.hold == ds.hold
    with pytest.raises(TypeError):
        name, value, doc = ir.params[0]


@pytest.mark.parametrize("path, base", [("pneumatic_rig", "zd_err"), ("super_twisting", "sigma")])
def test_a_lone_square_root_power_is_a_sqrt(path, base):
    """Levant's sign(z0 - x)|z0 - x|^(1/2) and the super-twisting law's sign(sigma)|sigma|^(1/2)
    have no partner power: each is a square root of |v| with its sign, not the sig helper's pow
    (verify holds the step to the model within 1e-12 and to the reference bit for bit)."""
    spec = load_spec(EXAMPLES / f"{path}.toml")
    src = build(spec, run_check=False).files[f"{spec.name}.c"]
    step = src[src.index(f"void {spec.name}_step("):]
    assert f"sqrt(abs_{base}_1_2)" in step and f"{spec.name}_sig(" not in src
