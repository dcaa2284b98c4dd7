"""The Python API (issue 14, item 1): designer.load -> Design, its methods, designer.verify, the
package's face (dir, __all__, docstrings, python -m designer) and the tutorial notebook.

Every number is compared with a value derived here independently of the package: hashes with
hashlib, the TOML with tomllib, the law's expressions with the generated Python reference's
step, the transfer functions with their closed forms, the time series with the scenario's own
formulas."""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import math
import os
import subprocess
import sys
import time
import tomllib
import types

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, make_spec, one_worker, to_toml

import designer
from designer.build import artefact_names, build
from designer.checks import SEVERITIES, STATUSES
from designer.errors import DesignerError, SpecError
from designer.spec.edit import locate

PAPER = EXAMPLES / "paper_sim.toml"


@pytest.fixture(scope="module")
def paper():
    return designer.load(PAPER)


def _module(text: str, name: str) -> types.ModuleType:
    mod = types.ModuleType(name)
    exec(compile(text, f"{name}.py", "exec"), mod.__dict__)  # noqa: S102 - the reference just generated
    return mod


# --------------------------------------------------------------------------- load
@one_worker("paper")
def test_load_takes_a_path_a_pathlib_path_and_toml_text(paper):
    text = PAPER.read_text()
    by_str = designer.load(str(PAPER))
    by_text = designer.load(text)
    by_bytes = designer.load(text.encode())
    want = hashlib.sha256(PAPER.read_bytes()).hexdigest()
    for d in (paper, by_str, by_text, by_bytes):
        assert isinstance(d, designer.Design)
        assert d.sha256 == want and d.source == text and d.name == "paper_sim"
    assert by_text.spec == dataclasses.replace(paper.spec, origin=by_text.origin)
    assert by_text.origin == "<text>" and paper.origin == str(PAPER)


@pytest.mark.parametrize("source,key", [
    ('name = 1\nsample_time = 1e-4\n', "name"),
    (to_toml(make_spec(**{"controller.rhoo": 2.0})), "controller.rhoo"),
    (to_toml(make_spec(**{"controller.filter.T": -1.0})), "controller.filter.T"),
    ("no/such/spec.toml", "spec"),
])  # fmt: skip
def test_load_refuses_bad_input_naming_the_key(source, key):
    with pytest.raises(SpecError) as exc:
        designer.load(source)
    assert exc.value.key == key


# --------------------------------------------------------------------------- with_params
@one_worker("paper")
def test_with_params_is_a_new_spec_with_its_own_text_and_hash(paper):
    d2 = paper.with_params(rho=160.0, T=0.025, k=1.5, **{"simulation.duration": 3.0})
    assert d2 is not paper and d2.sha256 != paper.sha256
    assert d2.sha256 == hashlib.sha256(d2.source.encode("utf-8")).hexdigest()
    doc = tomllib.loads(d2.source)
    assert doc["controller"]["rho"] == 160.0 and doc["controller"]["filter"] == {"order": 2, "T": 0.025, "k": 1.5}
    assert doc["simulation"]["duration"] == 3.0
    assert d2.spec.gains["rho"] == 160.0 and d2.spec.gains["T"] == 0.025 and d2.spec.gains["k"] == 1.5
    assert d2.parameters["rho"] == 160.0
    # everything else is as before, and the original is untouched
    assert dataclasses.replace(d2.spec, gains=paper.spec.gains, source=paper.source, sha256=paper.sha256,
                               origin=paper.origin, simulation=paper.spec.simulation) == paper.spec  # fmt: skip
    assert paper.spec.gains["rho"] == 150.0 and tomllib.loads(paper.source)["controller"]["rho"] == 150.0
    # the text reads back to the same design, wherever it is read from
    assert designer.load(d2.source).spec == dataclasses.replace(d2.spec, origin="<text>")
    assert paper.with_params() is paper


@pytest.mark.slow
def test_with_params_sets_plant_parameters_and_filter_settings_by_name():
    pend = designer.load(EXAMPLES / "pendulum.toml")
    d = pend.with_params(m=2.0, order=1, k=None)
    assert d.spec.plant.params["m"] == 2.0 and d.spec.gains["order"] == 1 and d.spec.gains["k"] is None
    assert d.spec.simulation.plant.params["m"] == pend.spec.simulation.plant.params["m"]  # the true plant is its own
    assert "k" not in tomllib.loads(d.source)["controller"]["filter"]
    st = designer.load(EXAMPLES / "super_twisting.toml").with_params(k2=40.0)  # a custom law's gain
    assert st.spec.gains["k2"] == 40.0


@one_worker("paper")
@pytest.mark.parametrize("changes,key", [
    ({"bogus": 1.0}, "bogus"),
    ({"rho": -5.0}, "controller.rho"),
    ({"k": None}, "controller.filter.k"),  # a second-order filter needs its damping
    ({"order": 3}, "controller.filter.order"),
    ({"p": 4}, "controller.p"),
    ({"rho": object()}, "rho"),
])  # fmt: skip
def test_with_params_refuses_naming_the_key(paper, changes, key):
    with pytest.raises(SpecError) as exc:
        paper.with_params(**changes)
    assert exc.value.key == key
    if key == "bogus":
        assert "unknown name" in exc.value.message and "rho" in exc.value.message


@one_worker("paper")
def test_with_params_refuses_an_ambiguous_name(paper):
    """A bare name found in two tables (a gain and a plant parameter of one name, where the spec
    allows it) is refused with the dotted keys to choose from; a dotted key is never ambiguous."""
    doc = {"controller": {"law": "custom", "gains": {"c": 1.0}}, "plant": {"params": {"c": 2.0}}}
    with pytest.raises(SpecError) as exc:
        locate(doc, "c")
    assert exc.value.key == "c" and "ambiguous" in exc.value.message
    assert "controller.gains.c" in exc.value.message and "plant.params.c" in exc.value.message
    assert locate(doc, "plant.params.c") == ["plant", "params", "c"]
    assert paper.with_params(**{"controller.rho": 170.0}).spec.gains["rho"] == 170.0


@one_worker("paper")
def test_build_refuses_a_spec_changed_behind_its_text(paper):
    """The bug: dataclasses.replace(spec, gains=... rho=5) generated C with rho = 5 while the
    manifest kept the old spec and hash (verify then failed).  Now build refuses such a spec."""
    bad = dataclasses.replace(paper.spec, gains=dict(paper.spec.gains, rho=5.0))
    with pytest.raises(DesignerError, match="gains"):
        build(bad, run_check=False)
    with pytest.raises(DesignerError, match="gains"):
        designer.Design(bad)
    with pytest.raises(DesignerError, match="hash"):
        build(dataclasses.replace(paper.spec, sha256="0" * 64), run_check=False)
    good = paper.with_params(rho=5.0)
    files = build(good.spec, run_check=False).files
    man = json.loads(files["manifest.json"])
    assert man["spec_source"] == good.source
    assert man["spec_sha256"] == hashlib.sha256(good.source.encode()).hexdigest()
    ref = _module(files["paper_sim_ref.py"], "paper_sim_ref")
    assert ref.PARAMS_DEFAULT["rho"] == 5.0


# --------------------------------------------------------------------------- the law's expressions
def _random_states(ref, law, rng):
    ctrl = ref.Controller()
    values = {}
    for sym in law.states:
        v = 0.0 if sym.name == "zd_first" else float(rng.uniform(-2.0, 2.0))
        setattr(ctrl.state, sym.name, v)
        values[sym] = v
    return ctrl, values


@pytest.mark.parametrize("example", ["paper_sim", "pendulum", "super_twisting"])
def test_law_expressions_lambdify_to_the_generated_reference(example):
    """sympy.lambdify (numpy and math) of Design.law's sigma, tau, u and the state rates equals
    the generated Python reference's step on random inputs and states, to 1e-12."""
    import sympy as sp

    d = designer.load(EXAMPLES / f"{example}.toml")
    law = d.law
    ref = _module(build(d.spec, backends=("python",), run_check=False).files[f"{example}_ref.py"], f"{example}_ref")
    assert [s.name for s in law.inputs] == ["x", "y", "xd", "xd_dot", "xd_ddot", "ude_enable"]
    names = ["sigma", "tau", "u"]
    exprs = [law.sigma, law.tau, law.u]
    rates = law.estimator
    assert rates, "every example's law has states"
    f_math = sp.lambdify(law.args, [law.numeric(e) for e in exprs + list(rates.values())], "math")
    f_np = law.lambdify(exprs + list(rates.values()))  # numpy, vectorised
    ts = d.parameters["Ts"]
    rng = np.random.default_rng(14)
    rows = []
    for _ in range(300):
        ins = [float(v) for v in rng.uniform(-2.0, 2.0, 5)] + [int(rng.integers(0, 2))]
        ctrl, states = _random_states(ref, law, rng)
        before = {n: getattr(ctrl.state, n) for n in rates}
        out = ctrl.step(*ins)
        assert out.fault == 0
        got = f_math(*ins, *[states[s] for s in law.states])
        want = [getattr(out, n) for n in names]
        for n, g, w in zip(names, got, want):
            assert abs(g - w) <= 1e-12 * max(1.0, abs(w)), (n, ins, g, w)
        for (n, rate), g in zip(rates.items(), got[len(names):]):  # next state = state + Ts * rate
            nxt = getattr(ctrl.state, n)
            assert abs((before[n] + ts * g) - nxt) <= 1e-12 * max(1.0, abs(nxt)), (n, ins)
        rows.append(ins + [states[s] for s in law.states] + got)
    rows = np.array(rows, dtype=float)
    k = len(law.args)
    vec = f_np(*[rows[:, i] for i in range(k)])
    for j, v in enumerate(vec):
        assert np.allclose(np.broadcast_to(v, len(rows)), rows[:, k + j], rtol=1e-12, atol=1e-12)


@one_worker("paper")
def test_custom_nodes_rewrite_to_elementary_functions(paper):
    import sympy as sp

    from designer.symbolic import Clamp, Select, Sig

    u = paper.law.u
    plain = u.rewrite(sp.Piecewise)
    assert not plain.has(Clamp, Select, Sig)
    f, g = (sp.lambdify(paper.law.args, paper.law.numeric(e), "math") for e in (u, plain))
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = [float(v) for v in rng.uniform(-3, 3, 5)] + [int(rng.integers(0, 2))] + [float(v) for v in rng.uniform(-3, 3, 2)]
        assert f(*a) == pytest.approx(g(*a), rel=1e-14, abs=1e-14)
    assert math.isnan(sp.lambdify(sp.Symbol("v"), Clamp(sp.Symbol("v"), -1, 1), "math")(math.nan))


# --------------------------------------------------------------------------- transfer functions
@one_worker("paper")
def test_transfer_functions_are_named_and_match_the_closed_forms(paper):
    import control as ct

    tfs = paper.transfer_functions()
    T, k = paper.spec.gains["T"], paper.spec.gains["k"]
    gf, e = tfs["Gf"], tfs["E"]
    assert (gf.input_labels, gf.output_labels) == (["w"], ["w_hat"])
    assert (e.input_labels, e.output_labels) == (["w"], ["w_tilde"])
    assert tfs["loop"].input_labels == ["tau_in"] and tfs["plant"].output_labels == ["e1", "e2"]
    assert tfs["closed_loop"].output_labels == ["e1", "e2", "sigma", "w_hat", "u_n", "tau"]
    # Gf = 1/(T^2 s^2 + 2 T k s + 1), E = 1 - Gf
    assert ct.dcgain(gf) == pytest.approx(1.0, rel=1e-12)
    assert ct.dcgain(e) == pytest.approx(0.0, abs=1e-12)
    want = np.sort_complex(np.roots([T * T, 2 * T * k, 1.0]))
    assert np.allclose(np.sort_complex(gf.poles()), want, rtol=1e-10)
    for w in (0.1, 1.0, 13.0, 400.0):
        s = 1j * w
        d = T * T * s * s + 2 * T * k * s + 1
        assert complex(gf(s)) == pytest.approx(1 / d, rel=1e-10)
        assert complex(e(s)) == pytest.approx((T * T * s * s + 2 * T * k * s) / d, rel=1e-10)
    assert complex(tfs["estimator"](1j)) == pytest.approx(-paper.spec.gains["rho"] / (T * 1j * (T * 1j + 2 * k)), rel=1e-10)


def test_loop_broken_at_the_plant_input_matches_its_closed_form():
    """p = q: the loop is linear.  With sigma = e1 + e2, u_eq = -e2 - rho sigma and the paper's
    estimator u_n = -rho Gf/(1 - Gf) sigma on the double integrator (4):
    L(s) = 1/s + rho (s + 1) / (s^2 (1 - Gf)), and the closed-loop poles are the roots of
    (s + 1)(T^2 s^3 + 2 T k s^2 + rho T^2 s^2 + 2 rho T k s + rho)."""
    import control as ct

    rho, T, k = 40.0, 0.05, 1.5
    text = to_toml(make_spec(**{"controller.p": 3, "controller.q": 3, "controller.rho": rho,
                                "controller.filter": {"order": 2, "T": T, "k": k}}))  # fmt: skip
    tfs = designer.load(text).transfer_functions()
    loop = tfs["loop"]
    for w in (0.3, 2.0, 30.0, 500.0):
        s = 1j * w
        gf = 1 / (T * T * s * s + 2 * T * k * s + 1)
        assert complex(loop(s)) == pytest.approx(1 / s + rho * (s + 1) / (s * s * (1 - gf)), rel=1e-9)
    char = np.polymul([1.0, 1.0], [T * T, 2 * T * k + rho * T * T, 2 * rho * T * k, rho])
    want = np.sort_complex(np.roots(char))
    assert np.allclose(np.sort_complex(ct.feedback(loop, 1).poles()), want, rtol=1e-8)
    assert np.allclose(np.sort_complex(tfs["closed_loop"].poles()), want, rtol=1e-8)


def test_transfer_functions_need_the_ntsm_ude_law():
    with pytest.raises(DesignerError, match="ntsm_ude"):
        designer.load(EXAMPLES / "super_twisting.toml").transfer_functions()


# --------------------------------------------------------------------------- check, generate, verify
@one_worker("paper")
@pytest.mark.slow
def test_check_generate_and_verify(paper, tmp_path):
    results = paper.check()
    assert len(results) > 5 and results.ok and results.worst in SEVERITIES
    for r in results:
        assert r.id and r.status in STATUSES and r.severity in SEVERITIES and isinstance(r.message, str)
    assert results["l.sim"].status == "measured"
    assert "pass" in str(results) and paper.name in str(results)
    out = paper.generate(tmp_path / "gen")
    assert {p.name for p in out.iterdir()} == artefact_names(paper.spec)
    man = json.loads((out / "manifest.json").read_text())
    assert man["spec_source"] == PAPER.read_text()
    assert man["spec_sha256"] == hashlib.sha256(PAPER.read_bytes()).hexdigest()
    # the function, not a module swapped into one (help(designer.verify) documents the function)
    assert inspect.isfunction(designer.verify) and "out_dir" in inspect.signature(designer.verify).parameters
    report = designer.verify(out)
    assert report.ok, report.format()
    # a hand-edited file is what verify refuses
    c = out / "paper_sim.c"
    c.write_text(c.read_text().replace("150.0", "151.0"))
    with pytest.raises(DesignerError):
        designer.verify(out)


@pytest.mark.slow
def test_generate_refuses_a_design_a_check_rejects(tmp_path):
    d = designer.load(to_toml(make_spec(**{"controller.filter.T": 0.5, "controller.filter.k": 0.05,
                                           "sample_time": 0.2})))  # fmt: skip
    res = d.check()
    assert not res.ok and res.errors and all(r.severity == "error" for r in res.errors)
    with pytest.raises(DesignerError, match="check found an error"):
        d.generate(tmp_path / "no")
    assert not (tmp_path / "no").exists()


# --------------------------------------------------------------------------- simulate
@one_worker("paper")
@pytest.mark.slow
def test_simulate_keeps_the_time_series(paper):
    d = paper.with_params(**{"simulation.duration": 1.0})
    res = d.simulate(compare=["fosm"])
    assert list(res.keys()) == [d.spec.law, "fosm"] and len(res) == 2  # the spec's own law first
    ts = d.spec.sample_time
    for key in res:
        run = res[key]
        assert run is res.laws[key]
        t = run.t
        assert len(t) == round(1.0 / ts) and t[0] == 0.0
        assert np.allclose(np.diff(t), ts, rtol=1e-9, atol=0)
        for name in ("x", "y", "u", "sigma", "w", "w_hat"):
            assert isinstance(getattr(run, name), np.ndarray) and getattr(run, name).shape == t.shape
        assert run.x[0] == 0.5 and run.y[0] == 0.0
        assert np.allclose(run.xd, np.sin(t), rtol=0, atol=1e-12)
        assert np.allclose(run.w, 0.5 + 0.5 * np.sin(2 * t) + 0.3 * np.sin(5 * t), rtol=0, atol=1e-12)
        assert np.all(np.abs(run.u) <= 100.0)
        assert np.allclose(run.e1, run.x - run.xd, rtol=0, atol=1e-12)
        l2 = math.sqrt(float(np.mean(run.e1**2)))
        assert res.metrics[key]["l2"] == pytest.approx(l2, rel=1e-12)
        assert res.metrics[key]["max_abs_u"] == pytest.approx(float(np.max(np.abs(run.u))), rel=1e-15)
    main = res["ntsm_ude"]
    assert res.t is not None and np.array_equal(res.t, main.t) and res.main is main
    e2 = main.y - main["xd_dot"]
    assert np.allclose(main.sigma, main.e1 + np.sign(e2) * np.abs(e2) ** (5 / 3), rtol=1e-9, atol=1e-12)
    assert np.any(main.w_hat != 0) and np.all(res["fosm"].w_hat == 0)
    assert res.out is None
    with pytest.raises(KeyError, match="pid"):
        res["pid"]
    with pytest.raises(ValueError, match="fosmm"):
        d.simulate(compare=["fosmm"])


@one_worker("paper")
@pytest.mark.slow
def test_simulate_all_writes_figures_where_asked(paper, tmp_path):
    d = paper.with_params(**{"simulation.duration": 0.3})
    res = d.simulate(compare="all", out=tmp_path / "sim")
    assert len(res) == 7 and next(iter(res)) == "ntsm_ude" and res.out == tmp_path / "sim"
    assert json.loads((tmp_path / "sim" / "metrics.json").read_text())["laws"].keys() == res.metrics.keys()
    assert sorted(p.name for p in res.out.glob("*.png")) == sorted(res.doc["figures"]) != []


@one_worker("paper")
@pytest.mark.slow
def test_to_dataframe(paper):
    res = paper.with_params(**{"simulation.duration": 0.2}).simulate()
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pandas"):
            res.to_dataframe()
        pytest.skip("pandas is not installed: to_dataframe() says so")
    frame = res.to_dataframe()
    run = res["ntsm_ude"]
    assert len(frame) == len(run) and list(frame.columns) == ["law", *run.columns]
    assert np.array_equal(frame["x"].to_numpy(), run.x)


# --------------------------------------------------------------------------- analyze
@one_worker("paper")
def test_analyze_linear_figures(paper):
    result = paper.analyze(measure=False, grid_points=3)
    T, k = paper.spec.gains["T"], paper.spec.gains["k"]
    # |Gf(jw)|^2 = 1/2: with u = (T w)^2, u^2 + (4k^2 - 2) u - 1 = 0
    b = 4 * k * k - 2
    want = math.sqrt((-b + math.sqrt(b * b + 4)) / 2) / T
    assert result["bandwidth_rad_s"] == pytest.approx(want, rel=1e-6)
    assert result["closed_loop_stable"] is True
    with pytest.raises(DesignerError, match="ntsm_ude"):
        designer.load(EXAMPLES / "super_twisting.toml").analyze(measure=False)


# --------------------------------------------------------------------------- the package's face
def test_import_designer_is_cheap_and_dir_is_the_api():
    code = ("import sys, designer; print(sorted(m for m in ('sympy', 'numpy', 'control', 'designer.api') "
            "if m in sys.modules)); print(dir(designer))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0] == "[]"
    for name in ("load", "Design", "verify", "SpecError", "__version__"):
        assert name in out[1]
    assert set(designer.__all__) <= set(dir(designer))


def test_python_m_designer():
    res = subprocess.run([sys.executable, "-m", "designer", "--help"], capture_output=True, text=True, timeout=120,
                         check=False)
    assert res.returncode == 0, res.stderr
    assert "usage: designer" in res.stdout and "generate" in res.stdout


@pytest.mark.slow
def test_no_import_switches_the_matplotlib_backend():
    code = """
import importlib, pkgutil, matplotlib
matplotlib.use("svg")
import designer
for info in pkgutil.walk_packages(designer.__path__, prefix="designer."):
    if not info.name.endswith("__main__"):
        importlib.import_module(info.name)
import designer.api, designer.verification
print(matplotlib.get_backend())
"""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, check=False)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip().splitlines()[-1] == "svg"


def _api_callables():
    """(qualified name, callable) of every function and method of the API."""
    out = []
    for name in designer.__all__:
        obj = getattr(designer, name)
        if inspect.isfunction(obj):
            out.append((name, obj))
        elif inspect.isclass(obj) and not issubclass(obj, Exception):
            out.append((name, obj))
            for mname, m in vars(obj).items():
                if mname.startswith("_"):
                    continue
                if isinstance(m, property) or inspect.isfunction(m):
                    out.append((f"{name}.{mname}", m))
    return out


def test_every_api_function_has_a_numpydoc_docstring():
    callables = _api_callables()
    assert {"load", "Design.with_params", "Design.simulate", "Design.transfer_functions", "Design.check",
            "Design.generate", "Design.analyze", "Design.law", "LawExpressions.lambdify"} <= {n for n, _ in callables}
    bad = []
    for name, obj in callables:
        doc = inspect.getdoc(obj.fget if isinstance(obj, property) else obj)
        if not doc:
            bad.append(f"{name}: no docstring")
            continue
        if isinstance(obj, property) or inspect.isclass(obj):
            continue
        sig = inspect.signature(obj)
        params = [p for p in sig.parameters.values() if p.name != "self"]
        if params and "Parameters\n----------" not in doc:
            bad.append(f"{name}: takes {', '.join(p.name for p in params)} but documents no Parameters")
        if sig.return_annotation not in (inspect.Signature.empty, None, "None") and "Returns\n-------" not in doc:
            bad.append(f"{name}: returns {sig.return_annotation} but documents no Returns")
    assert not bad, bad


def test_every_api_function_says_what_it_returns():
    missing = [n for n, obj in _api_callables() if inspect.isfunction(obj) and not n.endswith("__call__")
               and inspect.signature(obj).return_annotation is inspect.Signature.empty]  # fmt: skip
    assert not missing, f"annotate the return type of {missing}"


# --------------------------------------------------------------------------- the tutorial
@pytest.mark.slow
def test_tutorial_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    path = ROOT / "docs" / "tutorial.ipynb"
    nb = nbformat.read(path, as_version=4)
    t0 = time.perf_counter()
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}}).execute()  # fmt: skip
    elapsed = time.perf_counter() - t0
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors, errors
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "verify: PASS" in text
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, "the tutorial draws its simulation"
    assert elapsed < 300, f"the tutorial took {elapsed:.0f} s"
