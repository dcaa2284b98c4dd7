"""Generated C and Python: strict compilation, layout rules, determinism, the timing contract."""

import hashlib
import math
import subprocess
from types import MappingProxyType

import pytest
from conftest import EXAMPLES, make_spec, need_tool, to_toml

import designer
from designer.build import MANIFEST, artefact_family, artefact_names, build, target_of
from designer.codegen import BACKENDS, Backend, Target, artefacts
from designer.codegen.c import BACKEND as C
from designer.codegen.python import BACKEND as PY
from designer.codegen.python import PyPrinter
from designer.engine import Loop
from designer.errors import DesignerError
from designer.lowering import lower
from designer.model import build_model
from designer.spec import load_spec, parse_spec
from designer.util.cc import flags
from designer.util.files import write_files
from designer.verification import CController, load_generated, load_reference, open_controller

#: the project's flags (designer/util/cc.py) with the static-analysis warnings; -O comes per test
STRICT = list(flags("std", "warnings", "warnings_extra", "exact"))

SPECS = {
    "paper_sim": lambda: load_spec(EXAMPLES / "paper_sim.toml"),
    "pneumatic_rig": lambda: load_spec(EXAMPLES / "pneumatic_rig.toml"),
    "order1_pendulum": lambda: parse_spec(to_toml(make_spec(**{
        "name": "pend", "controller.filter": {"order": 1, "T": 0.02},
        "plant.f": "-(g0/l)*sin(x) - c*y", "plant.g": "1/(m*l**2)",
        "plant.params": {"g0": 9.81, "l": 0.5, "c": 0.1, "m": 1.0},
        "actuator": {"u_min": -20.0, "u_max": 20.0}})).encode()),
}  # fmt: skip


@pytest.fixture(params=sorted(SPECS))
def generated(request, tmp_path):
    spec = SPECS[request.param]()
    b = build(spec, run_check=False)  # the generated code is the subject here, not the design
    assert b.ok
    out = write_files(b.files, tmp_path / spec.name)
    return spec, out


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_strict_c99(generated, compiler, opt, tmp_path):
    cc = need_tool(compiler)
    spec, out = generated
    res = subprocess.run([cc, *STRICT, opt, "-c", str(out / f"{spec.name}.c"), "-o", str(tmp_path / "x.o")],
                         capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr


def test_compiles_as_cpp(generated, tmp_path):
    gxx = need_tool("g++")
    spec, out = generated
    main = tmp_path / "main.cpp"
    main.write_text(f'#include "{spec.name}.h"\nint main() {{ {spec.name}_params_t p; {spec.name}_state_t s; '
                    f"{spec.name}_in_t i = {{}}; {spec.name}_out_t o; {spec.name}_params_default(&p); "
                    f"{spec.name}_init(&s, &p); {spec.name}_step(&s, &p, &i, &o); return 0; }}\n")  # fmt: skip
    res = subprocess.run([gxx, "-x", "c++", "-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{out}",
                          str(out / f"{spec.name}.c"), str(main), "-o", str(tmp_path / "a.out")],
                         capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr


def test_no_globals_no_heap(generated, tmp_path):
    gcc = need_tool("gcc")
    nm = need_tool("nm")
    spec, out = generated
    obj = tmp_path / "x.o"
    subprocess.run([gcc, *flags("std", "opt"), "-c", str(out / f"{spec.name}.c"), "-o", str(obj)], check=True)
    lines = subprocess.run([nm, str(obj)], capture_output=True, text=True, check=True).stdout.splitlines()
    defined = {f[2]: f[1] for f in (ln.split() for ln in lines) if len(f) == 3}
    undefined = {f[1] for f in (ln.split() for ln in lines) if len(f) == 2 and f[0] == "U"}
    assert not [n for n, k in defined.items() if k in "BbDdCcGgSs"], defined  # no data: no state in globals
    assert not undefined & {"malloc", "calloc", "realloc", "free"}, undefined
    api = {f"{spec.name}_{fn}" for fn in ("params_default", "params_check", "init", "reset", "retune", "step")}
    assert {n for n, k in defined.items() if k == "T"} == api  # helpers are static


def test_preamble_every_file(generated):
    spec, out = generated
    for f in out.iterdir():
        if f.name == "manifest.json":
            continue
        head = "\n".join(f.read_text().splitlines()[:4])
        assert "DO NOT EDIT" in head and spec.sha256 in head and "templates/" in head


@pytest.mark.slow
def test_same_spec_same_bytes(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    a, b = build(spec).files, build(load_spec(EXAMPLES / "paper_sim.toml")).files
    assert a == b


@pytest.mark.slow
def test_two_instances_independent(tmp_path):
    """No hidden shared state: two C instances with different gains match two Python instances."""
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec).files, tmp_path / "g")
    ref = load_reference(out)
    c1 = open_controller(out)
    c2 = CController(c1.lib_path, c1.ir)  # a second instance in the same library
    c2.params.rho = 10.0
    c2.reset()
    p1, p2 = ref.Controller(), ref.Controller(rho=10.0)
    for kk in range(500):
        row = (0.3 * math.sin(kk * 1e-2), 0.1, 0.0, 0.0, 0.0, 1)
        for c, p in ((c1, p1), (c2, p2)):
            assert c.step_row(row) == list(p.step(*row[:5], ude_enable=row[5]))
    assert c1.step_row((0.1, 0, 0, 0, 0, 1)) != c2.step_row((0.1, 0, 0, 0, 0, 1))


@pytest.mark.slow
def test_timing_contract(tmp_path):
    """Outputs at k use the state at k; the state then advances by one forward-Euler step."""
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec).files, tmp_path / "g")
    ref = load_reference(out)
    ctl = ref.Controller()
    P = ref.PARAMS_DEFAULT
    e1, e2 = 0.2, -0.3
    o = ctl.step(e1, e2, 0.0, 0.0, 0.0, ude_enable=True)
    assert o.w_hat == 0.0  # initial state, no feed-through of this sample into w_hat
    sigma = e1 - abs(e2) ** (5 / 3)  # e2 < 0: real root
    assert o.sigma == pytest.approx(sigma, rel=1e-15)
    u_eq = -(3 / 5) * (-(abs(e2) ** (1 / 3))) - P["rho"] * sigma
    assert o.u_eq == pytest.approx(u_eq, rel=1e-14)
    # forward Euler of T^2 w'' + 2Tk w' + w = rho sigma - u_n with w(0) = w'(0) = 0
    zf1 = P["Ts"] * (P["rho"] * sigma) / P["T"] ** 2
    o2 = ctl.step(e1, e2, 0.0, 0.0, 0.0, ude_enable=True)
    assert o2.w_hat == 0.0  # zf0 advanced by Ts*zf1(0) = 0
    assert ctl.state.zf1 == pytest.approx(zf1 + P["Ts"] * ((P["rho"] * sigma - 0.0) / P["T"] ** 2
                                                          - 2 * P["k"] * zf1 / P["T"]), rel=1e-13)  # fmt: skip
    assert ctl.state.zf0 == pytest.approx(P["Ts"] * zf1, rel=1e-13)
    ctl.reset()
    assert ctl.state.zf0 == 0.0 and ctl.state.zf1 == 0.0


@pytest.mark.slow
def test_estimator_switch(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec).files, tmp_path / "g")
    ref = load_reference(out)
    ctl = ref.Controller()
    for _ in range(100):
        on = ctl.step(0.1, 0.0, 0.0, 0.0, 0.0, ude_enable=True)
    assert on.u_n == -on.w_hat != 0.0
    off = ctl.step(0.1, 0.0, 0.0, 0.0, 0.0, ude_enable=False)
    assert off.u_n == 0.0 and off.w_hat != 0.0  # the filter keeps estimating from rho*sigma


@pytest.mark.slow
def test_python_reference_api(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec).files, tmp_path / "g")
    ref = load_reference(out)
    assert ref.Controller(rho=3.0).params.rho == 3.0
    with pytest.raises(TypeError):
        ref.Controller(nonsense=1.0)
    o = ref.Controller().step(0.0, 0.0, 0.0, 0.0, 0.0)
    assert (o.u, o.sigma, o.w_hat) == (0.0, 0.0, 0.0)


@pytest.mark.slow
def test_saturation(tmp_path):
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    out = write_files(build(spec).files, tmp_path / "g")
    ref = load_reference(out)
    o = ref.Controller().step(100.0, 0.0, 0.0, 0.0, 0.0)
    assert o.u == -100.0 and o.u_raw < -100.0


# --------------------------------------------------------------------------- the backends' declarations
class _Listing(Backend):
    """A one-file backend, registered for a test only: the step's assignment names, one a line."""

    name = "listing"
    templates = "listing"
    files = MappingProxyType({"listing": "{name}_step.txt"})

    def printer(self, names, dtype="double"):
        return PyPrinter(names, "_")

    def artefacts(self, target):
        return {self.file("listing", target.ir.name): "".join(f"{a.name}\n" for a in target.ir.body)}


def _design_files(name: str, io: bool) -> set[str]:
    """The files of a design as CONTRACT sections 3, 4 and 11 name them (section 11: the example
    program and its two build files)."""
    return ({f"{name}.h", f"{name}.c", f"{name}_ref.py", f"{name}_example.c", "CMakeLists.txt", "Makefile"}
            | ({f"{name}_isr.h", f"{name}_isr.c"} if io else set()))  # fmt: skip


@pytest.mark.parametrize("key", ["paper_sim", "pneumatic_rig"])
def test_each_backend_writes_exactly_the_files_it_declares(key):
    """Without and with [io]: each backend writes the files it declares, and the design's files
    (what build writes, lists and removes) are the contract's, derived from the declarations."""
    spec = SPECS[key]()
    b = build(spec, run_check=False)
    io = spec.io is not None
    assert io == (key == "pneumatic_rig")
    target = target_of(spec, b.ir)
    for backend in BACKENDS.values():
        assert set(backend.artefacts(target)) == set(backend.file_names(spec.name, io))
    assert set(b.files) == artefact_names(spec) == _design_files(spec.name, io) | {MANIFEST}
    assert artefact_family(spec.name) == _design_files(spec.name, True)


def test_a_backend_writing_files_it_does_not_declare_is_refused(monkeypatch):
    class Undeclared(_Listing):
        def artefacts(self, target):
            return {"listing.txt": ""}

    monkeypatch.setitem(BACKENDS, "listing", Undeclared())
    spec = SPECS["paper_sim"]()
    target = Target(lower(build_model(spec)), spec.meta)
    refusal = r"listing backend wrote \['listing.txt'\] but declares \['paper_sim_step.txt'\]"
    with pytest.raises(ValueError, match=refusal):
        artefacts(target, ("c", "listing"))


def test_a_registered_backend_is_built_listed_verified_and_removed(monkeypatch, tmp_path):
    """A backend in the registry: build writes its file, artefact_names lists it, the directory's
    check regenerates and compares it (an edit is refused), a directory of the C and Python alone
    is accepted, the backend's file left beside it refused as stale and removed on regeneration."""
    monkeypatch.setitem(BACKENDS, "listing", _Listing())
    spec = SPECS["paper_sim"]()
    b = build(spec, run_check=False)
    step = "paper_sim_step.txt"
    assert set(b.files) == artefact_names(spec) == _design_files(spec.name, False) | {MANIFEST, step}
    assert b.files[step].splitlines()[:2] == ["e1", "e2"]  # the step's first signals (errors of section II)
    out = write_files(b.files, tmp_path / "all" / spec.name)
    assert load_generated(out).has(step)
    (out / step).write_text(b.files[step] + "e3\n")
    with pytest.raises(DesignerError, match=f"{step} is not what designer"):
        load_generated(out)

    alone = build(spec, backends=("c", "python"), run_check=False)
    assert step not in alone.files
    out2 = write_files(alone.files, tmp_path / "two" / spec.name)
    assert not load_generated(out2).has(step)
    (out2 / step).write_text(b.files[step])
    with pytest.raises(DesignerError, match=f"{step} in .* is not part of this design"):
        load_generated(out2)
    write_files(alone.files, out2, remove=artefact_family(spec.name))
    assert not (out2 / step).exists() and load_generated(out2).files.keys() == alone.files.keys() - {MANIFEST}


def test_every_tool_file_is_named_as_declared():
    """The tools' files (printed on request, never part of a design) are the names each backend
    declares; a role no backend prints is refused, by a backend with tools and one without."""
    loop = Loop(SPECS["pneumatic_rig"](), compile=False)  # [io] and a differentiator: every tool applies
    target, name = loop.target(), loop.spec.name
    options = {"helpers_test": {"helpers": ("sig",), "source": f"{name}.c.inc"}, "sensing": {"sim_source": "x.inc"}}
    known = {"sim": "_sim.c", "harness": "_harness.c", "eva": "_eva.c", "soak": "_soak.c",
             "helpers_test": "_helpers_test.c", "sensing": "_sensing.c"}  # fmt: skip
    assert set(known) <= set(C.tools)
    for role in C.tools:
        files = C.tool(role, target, **options.get(role, {}))
        assert set(files) == {C.file(role, name)}, role
        if role in known:
            assert C.file(role, name) == name + known[role]
        text = files[C.file(role, name)]
        assert text.startswith("/*") and spec_sha(loop.spec) in text, role  # the do-not-edit preamble
    assert set(PY.tool("sim", target)) == {PY.file("sim", name)} == {f"{name}_sim.py"}
    with pytest.raises(ValueError, match="prints no 'fmu' tool file"):
        C.tool("fmu", target)
    with pytest.raises(ValueError, match="the listing backend prints no 'sim' tool file"):
        _Listing().tool("sim", target)
    with pytest.raises(ValueError, match="needs the simulated world"):
        C.tool("sim", Target(loop.ir, loop.meta))


def spec_sha(spec) -> str:
    return hashlib.sha256(spec.source.encode()).hexdigest()


def test_spec_meta_is_what_every_preamble_quotes():
    """Spec.meta: the generator's version, the name, the sha256 of the spec file's bytes."""
    spec = SPECS["paper_sim"]()
    sha = hashlib.sha256((EXAMPLES / "paper_sim.toml").read_bytes()).hexdigest()
    assert spec.meta == {"version": designer.__version__, "name": "paper_sim", "spec_sha256": sha}
    text = C.artefacts(Target(lower(build_model(spec)), spec.meta))["paper_sim.h"]
    assert f"Spec 'paper_sim', sha256 {sha}." in text and f"designer {designer.__version__} " in text
