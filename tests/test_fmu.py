"""The FMUs of ``designer export fmu``, loaded and run by FMPy (no mocks): they validate, the
controller FMU equals the Python reference on verify's sequences within verify's bound, tuning
through FMI acts as ``<name>_retune``, the controller and plant FMUs in closed loop reproduce the
C engine of ``designer simulate``, and a malformed directory is refused as ``verify`` refuses it."""

from __future__ import annotations

import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, IN_CI, make_spec, need_tool, one_worker

from designer.build import build
from designer.cli import main
from designer.engine import Loop
from designer.export import controller_model, fmu_bytes, token
from designer.spec import load_spec
from designer.util.files import write_files
from designer.verification import REL_BOUND, load_generated
from designer.verification.reference import run_python
from designer.verification.sequences import verify_sequences

#: every test here takes the FMUs the module builds once (gen_dirs, exported)
pytestmark = one_worker("gen_dirs")

try:
    import fmpy
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.build import build_platform_binary
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd
    from fmpy.util import create_zip_archive
    from fmpy.validation import validate_fmu
except ImportError:  # the skip below says so
    fmpy = None

NAMES = ("paper_sim", "pneumatic_rig")
VERSIONS = (2, 3)
#: the closed-loop comparison's length, s, and (rig) the estimator switch-off inside it
LOOP_SECONDS = 2.0
RIG_OFF_AT = 1.0


@pytest.fixture(scope="module")
def fmpy_tools():
    """FMPy and a C compiler: a visible skip without them, a failure in CI."""
    if fmpy is None:
        if IN_CI:
            pytest.fail("fmpy is required in CI (pip install '.[test]')")
        pytest.skip("fmpy not installed (pip install '.[test]')")
    need_tool("gcc")


@pytest.fixture(scope="module")
def gen_dirs(tmp_path_factory):
    """name -> a directory written by generate for the example (the design itself is not the subject)."""
    root = tmp_path_factory.mktemp("gen")
    out = {}
    for name in NAMES:
        b = build(load_spec(EXAMPLES / f"{name}.toml"), run_check=False)
        assert b.ok
        out[name] = write_files(b.files, root / name)
    return out


@pytest.fixture(scope="module")
def exported(fmpy_tools, gen_dirs, tmp_path_factory):
    """(name, fmi) -> (controller .fmu, plant .fmu, .ssp), exported through the command line."""
    root = tmp_path_factory.mktemp("fmu")
    cache = {}

    def get(name, fmi):
        if (name, fmi) not in cache:
            fmu, ssp = root / f"{name}_{fmi}.fmu", root / f"{name}_{fmi}.ssp"
            assert main(["export", "fmu", str(gen_dirs[name]), "--fmi", str(fmi), "--out", str(fmu)]) == 0
            assert main(["export", "fmu", str(gen_dirs[name]), "--fmi", str(fmi), "--out", str(ssp),
                         "--closed-loop"]) == 0  # fmt: skip
            with zipfile.ZipFile(ssp) as zf:
                plant = root / f"{name}_plant_{fmi}.fmu"
                plant.write_bytes(zf.read(f"resources/{name}_plant.fmu"))
                assert zf.read(f"resources/{name}.fmu") == fmu.read_bytes()  # one build, the same bytes
            cache[name, fmi] = (fmu, plant, ssp)
        return cache[name, fmi]

    return get


class Slave:
    """An FMU instance driven by FMPy's own FMU2Slave/FMU3Slave, one call per FMI function."""

    def __init__(self, path, instance="i", guid=None):
        self.md = read_model_description(str(path))
        self.fmi = int(self.md.fmiVersion[0])
        self.dir = extract(str(path))
        self.var = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.var.items()}
        cls = FMU3Slave if self.fmi == 3 else FMU2Slave
        self.fmu = cls(guid=guid or self.md.guid, unzipDirectory=self.dir,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance)  # fmt: skip
        self.fmu.instantiate()
        f = self.fmu
        self.set_real = f.setFloat64 if self.fmi == 3 else f.setReal
        self.get_real = f.getFloat64 if self.fmi == 3 else f.getReal
        self.get_int = f.getInt32 if self.fmi == 3 else f.getInteger
        self.t = 0.0

    def start(self, **params):
        if self.fmi == 2:
            self.fmu.setupExperiment(startTime=0.0)
        if params:
            self.set_real([self.vr[n] for n in params], [float(v) for v in params.values()])
        if self.fmi == 2:
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        return self

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def _run_controller(path, inputs, ts, outputs, **params):
    """The controller FMU over input rows (x, y, xd, xd_dot, xd_ddot, ude_enable), one doStep of Ts
    each; one row of outputs per sample (the fault as a float)."""
    s = Slave(path).start(**params)
    real_in = [s.vr[n] for n in ("x", "y", "xd", "xd_dot", "xd_ddot")]
    real_out = [s.vr[o] for o in outputs if o != "fault"]
    rows = []
    for r in inputs:
        s.set_real(real_in, [float(v) for v in r[:5]])
        s.fmu.setBoolean([s.vr["ude_enable"]], [bool(r[5])])
        s.step(ts)
        rows.append(list(s.get_real(real_out)) + [float(s.get_int([s.vr["fault"]])[0])])
    s.close()
    return np.array(rows)


def _rel(a, b):
    """max |a - b| / max(|a|, |b|) over the finite pairs (verify's element-wise measure), and
    whether the non-finite values agree exactly."""
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.where(both, np.abs(a - b), 0.0)
    scale = np.maximum(np.abs(a), np.abs(b))
    rel = np.where(diff == 0, 0.0, diff / np.where(scale == 0, 1.0, scale))
    same = bool(np.all((np.isnan(a) == np.isnan(b)) & (np.isinf(a) == np.isinf(b)) & (~np.isinf(a) | (a == b))))
    return float(rel.max(initial=0.0)), same


# --------------------------------------------------------------------------- validation, contents
@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_fmus_validate_and_ship_the_verified_sources(name, fmi, gen_dirs, exported):
    fmu, plant, ssp = exported(name, fmi)
    assert validate_fmu(str(fmu)) == []
    assert validate_fmu(str(plant)) == []
    with zipfile.ZipFile(fmu) as zf:
        names = set(zf.namelist())
        for f in (f"{name}.c", f"{name}.h"):  # unmodified: the bytes whose hashes verify checked
            assert zf.read(f"sources/{f}") == (gen_dirs[name] / f).read_bytes()
        platform = "linux64" if fmi == 2 else "x86_64-linux"
        assert f"binaries/{platform}/{name}.so" in names
        assert ("sources/buildDescription.xml" in names) == (fmi == 3)
        assert "documentation/licenses/fmi-standard-headers.txt" in names
        assert not [n for n in names if n.endswith("Functions.h")]  # the importer brings its own headers
        sha = load_spec(EXAMPLES / f"{name}.toml").sha256
        for entry in names:  # every text file but the vendored licence opens with the preamble
            if entry.endswith((".c", ".h", ".xml")):
                head = "\n".join(zf.read(entry).decode().splitlines()[:6])
                assert "DO NOT EDIT" in head and sha in head and "templates/" in head, entry
    md = read_model_description(str(fmu))
    spec = load_spec(EXAMPLES / f"{name}.toml")
    assert md.guid == token(spec.sha256, "controller", fmi)
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    var = {v.name: v for v in md.modelVariables}
    assert var["Ts"].variability == "fixed" and float(var["Ts"].start) == spec.sample_time
    gains = [p.name for p in load_generated(gen_dirs[name]).ir.params if p.name != "Ts"]
    assert gains and all(var[g].causality == "parameter" and var[g].variability == "tunable" for g in gains)
    assert {n for n, v in var.items() if v.causality == "input"} == {"x", "y", "xd", "xd_dot", "xd_ddot", "ude_enable"}
    assert {"u", "sigma", "w_hat", "fault"} <= {n for n, v in var.items() if v.causality == "output"}
    assert [u.dependencies for u in md.outputs] == [[] for _ in md.outputs]  # no feedthrough
    if fmi == 3:
        assert float(md.coSimulation.fixedInternalStepSize) == spec.sample_time
    ssd = read_ssd(str(ssp))  # validated against the SSP 1.0 schema
    assert [e.name for e in ssd.system.elements] == ["controller", "plant"]


@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
def test_units_from_the_spec_are_declared_and_valid(fmi, fmpy_tools, gen_dirs, tmp_path):
    """With [units] (here passed as the spec would give them) every unit a variable carries is
    declared; without them (the examples) no variable has a unit."""
    gen = load_generated(gen_dirs["paper_sim"])
    path = tmp_path / "u.fmu"
    path.write_bytes(fmu_bytes(controller_model(gen, units={"x": "m", "u": "N", "time": "s"}), fmi))
    assert validate_fmu(str(path)) == []
    var = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert (var["x"].unit, var["u"].unit, var["Ts"].unit, var["rho"].unit) == ("m", "N", "s", None)
    plain = tmp_path / "p.fmu"
    plain.write_bytes(fmu_bytes(controller_model(gen), fmi))
    assert all(v.unit is None for v in read_model_description(str(plain)).modelVariables)


# --------------------------------------------------------------------------- the controller vs the reference
@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_controller_fmu_equals_the_python_reference(name, fmi, gen_dirs, exported):
    """verify's sequences (closed loop, random, edge cases of e2, NaN/inf faults) through FMPy: every
    output of every sample within verify's bound of the Python reference, non-finite values equal."""
    gen = load_generated(gen_dirs[name])
    fmu, _, _ = exported(name, fmi)
    outputs = [o.name for o in gen.ir.outputs]
    assert outputs[-1] == "fault"
    worst = 0.0
    for seq in verify_sequences(gen.model, gen.reference):
        c = _run_controller(fmu, seq.inputs, gen.spec.sample_time, outputs)
        py = run_python(gen.reference, seq.inputs)
        rel, same = _rel(c, py)
        assert same, seq.name
        assert rel <= REL_BOUND, (seq.name, rel)
        assert np.array_equal(c[:, -1], py[:, -1]), seq.name
        worst = max(worst, rel)
    print(f"{name} FMI {fmi}: max relative difference FMU vs Python reference {worst:.3g}")


@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
def test_an_importer_rebuilds_the_binary_from_the_sources(fmi, gen_dirs, exported, tmp_path):
    """FMPy's build from sources/ (FMI 2: <SourceFiles>, FMI 3: buildDescription.xml, with FMPy's
    own FMI headers) gives a binary that computes what the shipped one does."""
    fmu, _, _ = exported("paper_sim", fmi)
    d = Path(extract(str(fmu)))
    shutil.rmtree(d / "binaries")
    build_platform_binary(str(d))
    rebuilt = tmp_path / "rebuilt.fmu"
    create_zip_archive(str(rebuilt), str(d))
    shutil.rmtree(d, ignore_errors=True)
    gen = load_generated(gen_dirs["paper_sim"])
    rows = verify_sequences(gen.model, gen.reference)[1].inputs[:300]
    outputs = [o.name for o in gen.ir.outputs]
    a = _run_controller(fmu, rows, gen.spec.sample_time, outputs)
    b = _run_controller(rebuilt, rows, gen.spec.sample_time, outputs)
    assert _rel(a, b)[0] <= REL_BOUND


@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
def test_start_values_are_the_c_defaults_and_steps_are_checked(fmi, gen_dirs, exported):
    """The XML start values are what the C starts with; Ts is fixed after initialization; a step
    that is not a whole multiple of Ts is refused; a step of 4 Ts is 4 samples with the inputs held."""
    fmu, _, _ = exported("paper_sim", fmi)
    gen = load_generated(gen_dirs["paper_sim"])
    s = Slave(fmu).start()
    params = [v for v in s.md.modelVariables if v.causality == "parameter"]
    assert s.get_real([v.valueReference for v in params]) == [float(v.start) for v in params]
    ts = gen.spec.sample_time
    with pytest.raises(FMICallException):
        s.set_real([s.vr["Ts"]], [2 * ts])
    with pytest.raises(FMICallException):
        s.step(1.5 * ts)
    row = (0.3, -0.2, 0.1, 0.05, 0.0, 1)
    s.set_real([s.vr[n] for n in ("x", "y", "xd", "xd_dot", "xd_ddot")], list(row[:5]))
    s.step(4 * ts)
    u = s.get_real([s.vr["u"], s.vr["w_hat"]])
    s.close()
    ref = run_python(gen.reference, np.array([row] * 4))
    assert u == [ref[-1][0], ref[-1][2]]


@pytest.mark.slow
def test_wrong_token_and_two_independent_instances(gen_dirs, exported):
    fmu, _, _ = exported("paper_sim", 3)
    with pytest.raises(Exception, match="instantiate"):  # FMPy: "Failed to instantiate FMU"
        Slave(fmu, guid="{00000000-0000-0000-0000-000000000000}")
    gen = load_generated(gen_dirs["paper_sim"])
    rows = verify_sequences(gen.model, gen.reference)[0].inputs[:200]
    a, b = Slave(fmu, "a").start(rho=10.0), Slave(fmu, "b").start()  # one library, two instances
    got = {"a": [], "b": []}
    for r in rows:
        for key, s in (("a", a), ("b", b)):
            s.set_real([s.vr[n] for n in ("x", "y", "xd", "xd_dot", "xd_ddot")], [float(v) for v in r[:5]])
            s.fmu.setBoolean([s.vr["ude_enable"]], [bool(r[5])])
            s.step(gen.spec.sample_time)
            got[key].append(s.get_real([s.vr["u"]])[0])
    a.close()
    b.close()
    ctrl_a, ctrl_b = gen.reference.Controller(rho=10.0), gen.reference.Controller()
    assert got["a"] == [ctrl_a.step(*r[:5], ude_enable=int(r[5])).u for r in rows]
    assert got["b"] == [ctrl_b.step(*r[:5], ude_enable=int(r[5])).u for r in rows]
    assert got["a"] != got["b"]


# --------------------------------------------------------------------------- tuning through FMI
@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_tuning_through_fmi_acts_as_retune(name, fmi, gen_dirs, exported):
    """FMPy's own master (simulate_fmu): the inputs and a gain change half-way from its input table,
    another parameter through start_values.  The Python reference with the same override and
    ``params.rho = ...; retune()`` at the same sample gives the same outputs; without the change
    they differ."""
    gen = load_generated(gen_dirs[name])
    fmu, _, _ = exported(name, fmi)
    ts = gen.spec.sample_time
    rows = verify_sequences(gen.model, gen.reference)[0].inputs[:1000]
    n, half = len(rows), len(rows) // 2
    defaults = {p.name: float(p.value) for p in gen.ir.params}
    rho = np.where(np.arange(n) < half, defaults["rho"], 0.4 * defaults["rho"])
    sig = np.zeros(n, dtype=[("time", np.float64), ("x", np.float64), ("y", np.float64), ("xd", np.float64),
                             ("xd_dot", np.float64), ("xd_ddot", np.float64), ("ude_enable", np.bool_),
                             ("rho", np.float64)])  # fmt: skip
    sig["time"] = np.arange(n) * ts
    for j, col in enumerate(("x", "y", "xd", "xd_dot", "xd_ddot")):
        sig[col] = rows[:, j]
    sig["ude_enable"] = rows[:, 5] != 0
    sig["rho"] = rho
    k_new = 1.5 * defaults["k"]
    res = simulate_fmu(str(fmu), start_time=0.0, stop_time=n * ts, output_interval=ts, input=sig,
                       start_values={"k": k_new}, output=["u", "sigma", "w_hat"])  # fmt: skip
    got = np.column_stack([res["u"], res["sigma"], res["w_hat"]])[1:]  # row i + 1: the sample at t_i
    ctrl = gen.reference.Controller(k=k_new)
    want = []
    for i, r in enumerate(rows):
        if i == half:
            ctrl.params.rho = 0.4 * defaults["rho"]
            ctrl.retune()
        o = ctrl.step(*r[:5], ude_enable=int(r[5]))
        want.append((o.u, o.sigma, o.w_hat))
    want = np.array(want)
    assert got.shape == want.shape
    rel, same = _rel(got, want)
    assert same and rel <= REL_BOUND, rel
    untuned = run_python(gen.reference, rows)[:, :3]
    assert np.max(np.abs(untuned[half + 10:] - want[half + 10:])) > 1e-6  # the tuning shows


@pytest.mark.slow
def test_tuning_a_plant_parameter_of_the_compensation(fmpy_tools, tmp_path):
    """The nominal plant's parameters are tunable too: the pendulum's mass m, in step mode, against
    the reference with ``params.m = ...; retune()``."""
    b = build(load_spec(EXAMPLES / "pendulum.toml"), run_check=False)
    out = write_files(b.files, tmp_path / "pendulum")
    gen = load_generated(out)
    path = tmp_path / "pendulum.fmu"
    assert main(["export", "fmu", str(out), "--fmi", "2", "--out", str(path)]) == 0
    rows = verify_sequences(gen.model, gen.reference)[0].inputs[:400]
    s = Slave(path).start()
    ctrl = gen.reference.Controller()
    got, want = [], []
    for i, r in enumerate(rows):
        if i == 200:
            s.set_real([s.vr["m"]], [2.0])
            ctrl.params.m = 2.0
            ctrl.retune()
        s.set_real([s.vr[n] for n in ("x", "y", "xd", "xd_dot", "xd_ddot")], [float(v) for v in r[:5]])
        s.fmu.setBoolean([s.vr["ude_enable"]], [bool(r[5])])
        s.step(gen.spec.sample_time)
        got.append(s.get_real([s.vr["u"]])[0])
        want.append(ctrl.step(*r[:5], ude_enable=int(r[5])).u)
    s.close()
    rel, _ = _rel(np.array(got), np.array(want))
    assert rel <= REL_BOUND
    assert abs(got[-1] - run_python(gen.reference, rows)[-1][0]) > 1e-9


# --------------------------------------------------------------------------- the closed loop
def _closed_loop(ctrl_path, plant_path, n, ts, off_at):
    """Gauss-Seidel, controller first, step Ts: the plant's outputs at t_k into the controller, its
    u into the plant, both stepped over [t_k, t_k + Ts]."""
    c = Slave(ctrl_path, "controller").start()
    p = Slave(plant_path, "plant").start(**({} if off_at is None else {"estimator_off_at": off_at}))
    ins = ["x", "y", "xd", "xd_dot", "xd_ddot"]
    outs = ["u", "sigma", "w_hat", "e1", "e2"]
    rows = []
    for _ in range(n):
        w = p.get_real([p.vr[i] for i in ins] + [p.vr["x_true"]])
        ude = p.fmu.getBoolean([p.vr["ude_enable"]])[0]
        c.set_real([c.vr[i] for i in ins], w[:5])
        c.fmu.setBoolean([c.vr["ude_enable"]], [ude])
        c.step(ts)
        o = c.get_real([c.vr[i] for i in outs])
        fault = c.get_int([c.vr["fault"]])[0]
        p.set_real([p.vr["u"]], [o[0]])
        p.step(ts)
        rows.append([w[5], w[0], *w[1:5], float(ude), *o, float(fault)])
    c.close()
    p.close()
    return np.array(rows)


@pytest.mark.slow
@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_of_fmus_reproduces_simulate(name, fmi, exported):
    """The two FMUs of the SSP package in closed loop against the C engine ``designer simulate``
    runs (the rig with its noise, ADC and [io] maps, and the estimator switched off inside)."""
    spec = load_spec(EXAMPLES / f"{name}.toml")
    fmu, plant, _ = exported(name, fmi)
    off = RIG_OFF_AT if spec.simulation.estimator_off_at is not None else None
    n = round(LOOP_SECONDS / spec.sample_time)
    got = _closed_loop(fmu, plant, n, spec.sample_time, off)
    cols = ("x", "x_meas", "y", "xd", "xd_dot", "xd_ddot", "ude_enable", "u", "sigma", "w_hat", "e1", "e2", "fault")
    want = Loop(spec).run(n, cols=cols, ude_off_at=math.inf if off is None else off)
    assert want.shape == got.shape
    rel = max(_rel(got[:, j], want[:, j])[0] for j in range(len(cols)))
    assert rel <= REL_BOUND, rel
    if off is not None:
        assert want[:, cols.index("ude_enable")].min() == 0.0  # the switch happened inside the run
    print(f"{name} FMI {fmi}: closed loop of FMUs vs designer simulate's engine, {n} samples, max rel {rel:.3g}")


@pytest.mark.slow
def test_ssp_runs_in_fmpy(exported):
    """FMPy's SSP runner (FMI 2 only; a Jacobi master whose connectors start at 0, so it is not the
    engine's loop -- the Gauss-Seidel test above is) runs the package with every connection made."""
    _, _, ssp = exported("paper_sim", 2)
    res = simulate_ssp(str(ssp), stop_time=0.05, step_size=load_spec(EXAMPLES / "paper_sim.toml").sample_time)
    assert len(res) >= 499
    assert np.all(np.isfinite(res["controller.u"])) and np.all(np.isfinite(res["plant.x"]))
    for a, b in (("controller.x", "plant.x"), ("controller.xd", "plant.xd"), ("plant.u", "controller.u")):
        assert np.array_equal(res[a], res[b]), a
    assert abs(res["plant.x_true"][0] - 0.5) < 1e-3 and np.ptp(res["controller.u"]) > 0  # from x0, controlled


# --------------------------------------------------------------------------- refusals
def _both(args_export, args_verify, capsys):
    rc_e = main(args_export)
    err_e = capsys.readouterr().err
    rc_v = main(args_verify)
    err_v = capsys.readouterr().err
    return rc_e, err_e, rc_v, err_v


@pytest.mark.parametrize("damage", ["edited", "missing", "stale", "manifest", "not_a_dir"])
def test_a_malformed_directory_is_refused_as_verify_refuses_it(damage, gen_dirs, tmp_path, capsys):
    src = gen_dirs["paper_sim"]
    d = tmp_path / "d"
    shutil.copytree(src, d)
    if damage == "edited":
        (d / "paper_sim.c").write_text((d / "paper_sim.c").read_text() + "\n/* edited */\n")
    elif damage == "missing":
        (d / "paper_sim_ref.py").unlink()
    elif damage == "stale":
        (d / "paper_sim_isr.c").write_text("/* from an earlier design */\n")
    elif damage == "manifest":
        (d / "manifest.json").write_text("{not json")
    else:
        shutil.rmtree(d)
        d.write_text("a file")
    out = tmp_path / "x.fmu"
    for extra in ([], ["--closed-loop"]):
        target = out.with_suffix(".ssp") if extra else out
        rc_e, err_e, rc_v, err_v = _both(["export", "fmu", str(d), "--fmi", "2", "--out", str(target), *extra],
                                         ["verify", str(d)], capsys)  # fmt: skip
        assert rc_e == rc_v == 1
        assert err_e == err_v and err_e.count("\n") == 1 and "Traceback" not in err_e
        assert not target.exists() and not list(tmp_path.glob(".x.*"))


@pytest.mark.slow
def test_bad_arguments_one_line_and_nothing_written(gen_dirs, tmp_path, capsys, write_spec):
    d = gen_dirs["paper_sim"]
    assert main(["export", "fmu", str(d), "--fmi", "2", "--out", str(tmp_path / "x.zip")]) == 2
    assert main(["export", "fmu", str(d), "--fmi", "2", "--out", str(tmp_path / "x.fmu"), "--closed-loop"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "FILE.fmu" in err and "FILE.ssp" in err
    # no [simulation]: there is no plant to close the loop with
    b = build(load_spec(write_spec(make_spec(name="noloop"))), run_check=False)
    nd = write_files(b.files, tmp_path / "noloop")
    assert main(["export", "fmu", str(nd), "--fmi", "3", "--out", str(tmp_path / "x.ssp"), "--closed-loop"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[simulation]" in err
    assert not list(tmp_path.glob("x.*"))


# --------------------------------------------------------------------------- [export] fmu
@pytest.mark.slow
def test_export_option_of_generate(fmpy_tools, write_spec, tmp_path, capsys):
    doc = make_spec(name="exp", export={"fmu": [2, 3]})
    out = tmp_path / "out"
    assert main(["generate", str(write_spec(doc)), "--out", str(out)]) == 0
    for v in (2, 3):
        assert validate_fmu(str(out / f"exp_fmi{v}.fmu")) == []
    assert main(["verify", str(out)]) == 0  # the FMUs beside the sources do not disturb the directory
    capsys.readouterr()
    for bad in (4, [2, 2], "3", True):
        assert main(["generate", str(write_spec(make_spec(export={"fmu": bad}), "b.toml")), "--out",
                     str(tmp_path / "b")]) == 2  # fmt: skip
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "export.fmu" in err
    assert not (tmp_path / "b").exists()


@pytest.mark.slow
def test_same_directory_same_bytes(gen_dirs, tmp_path):
    """Deterministic: exporting again gives the same file (fixed zip times, the cached binary)."""
    need_tool("gcc")
    a, b = tmp_path / "a.fmu", tmp_path / "b.fmu"
    for p in (a, b):
        assert main(["export", "fmu", str(gen_dirs["paper_sim"]), "--fmi", "3", "--out", str(p)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert token("0" * 64, "controller", 2) != token("0" * 64, "controller", 3) != token("0" * 64, "plant", 3)
