"""The package's shape: import-linter's contracts, no cycle, public names documented, one source
of truth for the function catalogue and the reserved names (and the two bugs they fixed)."""

import ast
import importlib
import inspect
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import designer
from conftest import IN_CI, ROOT, make_spec, to_toml
from designer.cli import main
from designer.symbolic import catalogue

PACKAGE = Path(designer.__file__).resolve().parent


def test_import_contracts_hold():
    """lint-imports (the layers, no sibling cycles, the backends' and numerics' independence)."""
    tool = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    if not Path(tool).exists():
        if IN_CI:
            pytest.fail("lint-imports is required in CI (pip install '.[test]')")
        pytest.skip("import-linter not installed (pip install '.[test]')")
    res = subprocess.run([tool], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:]
    assert "0 broken" in res.stdout


def test_the_backends_load_nothing_of_the_spec_model_laws_or_plants():
    """``import designer.codegen`` (the package's ``__init__`` included) loads no module of the
    spec, the model, the laws, the plants or the lowering: the IR it prints holds records only."""
    code = "import designer.codegen, sys; print('\\n'.join(m for m in sys.modules if m.startswith('designer')))"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    loaded = set(res.stdout.split())
    assert {"designer.codegen", "designer.ir"} <= loaded, loaded  # the probe saw the package load
    for pkg in ("designer.spec", "designer.model", "designer.laws", "designer.plants", "designer.lowering"):
        assert not {m for m in loaded if m == pkg or m.startswith(pkg + ".")}, (pkg, sorted(loaded))


def _cycle(edges: dict) -> list | None:
    """One cycle of the directed graph ``edges`` (node -> successors) as a path ``[a, ..., a]``,
    or None: a depth-first search (iterative, no recursion limit) that meets a node still on its
    path."""
    state = {}  # node -> 1 on the current path, 2 done
    for root in sorted(edges):
        if root in state:
            continue
        path, stack = [root], [iter(sorted(edges.get(root, ())))]
        state[root] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(edges.get(nxt, ()))))
    return None


def test_the_cycle_finder_finds_a_cycle():
    """The search below can say no: a cycle two edges off the first root, a self-import, none."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"d", "b"}, "d": set()}) == ["b", "c", "b"]
    assert _cycle({"a": {"a"}}) == ["a", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def _import_graph():
    try:
        import grimp
    except ImportError:
        if IN_CI:
            pytest.fail("grimp (import-linter's graph) is required in CI (pip install '.[test]')")
        pytest.skip("grimp not installed (pip install '.[test]')")
    # grimp reads every import statement, those inside functions too
    graph = grimp.build_graph("designer", include_external_packages=False)
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def test_no_import_cycle_among_modules_or_first_level_packages():
    """No cycle among designer's modules, nor among its first-level packages (``designer.x``: a
    package with its submodules, or a top module), function-level imports counted."""
    modules = _import_graph()
    assert len(modules) > 100 and "designer.codegen.backend" in modules["designer.codegen"]  # a real graph
    assert _cycle(modules) is None

    def first_level(m):
        return ".".join(m.split(".")[:2])

    packages = {}
    for m, imported in modules.items():
        here = first_level(m)
        packages.setdefault(here, set()).update(first_level(n) for n in imported if first_level(n) != here)
    assert "designer.ir" in packages["designer.codegen"] and "designer.codegen" not in packages["designer.ir"]
    assert _cycle(packages) is None


def _modules():
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="designer."):
        if info.name.endswith("__main__"):
            continue
        yield importlib.import_module(info.name)


def _own(node) -> bool:
    """An import of the package itself (relative, or of ``designer``)."""
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] == "designer"
    return any(a.name.split(".")[0] == "designer" for a in node.names)


#: (module, imported module) pairs loaded in a function on purpose: the checks load the linear
#: analysis (python-control, scipy.signal, matplotlib: seconds of imports) when they are made, not
#: when ``generate`` reads a cached check's results (tests/test_cli.py holds that to it)
DEFERRED = {("checks/__init__.py", "analysis"), ("checks/__init__.py", "analysis.describing"),
            ("checks/__init__.py", "frequency"), ("checks/ntsm_ude.py", "analysis.transfer"),
            ("checks/section_v.py", "analysis.transfer")}  # fmt: skip


def test_no_function_local_imports():
    """The package's own modules are imported at the top of their modules: none is hidden in a
    function to dodge a cycle.  The command line, its entry point and the package's face are the
    exceptions (each command loads its stage when it runs, the entry point loads the command line
    inside the handler of an interrupt while it loads, and ``import designer`` loads the Python API
    on first use of one of its names, for start-up time; import-linter still sees those imports), and the
    :data:`DEFERRED` imports of the checks; a heavy third-party library needed by one path only
    (dask for a multi-worker sweep) may load late."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel in (Path("cli.py"), Path("__main__.py"), Path("__init__.py")):
            continue
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                found += [f"{rel}:{n.lineno}" for n in ast.walk(fn)
                          if isinstance(n, (ast.Import, ast.ImportFrom)) and _own(n)
                          and (rel.as_posix(), getattr(n, "module", None) or "") not in DEFERRED]  # fmt: skip
    assert not found, found


def test_every_public_function_has_a_docstring():
    """numpydoc docstrings on the public API: every name a package face exports (``__all__``) that
    is a function or class, and every public method of those classes, is documented."""
    missing = []
    for mod in _modules():
        names = getattr(mod, "__all__", None)
        if names is None:
            continue
        for name in names:
            obj = getattr(mod, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or obj.__module__ != mod.__name__:
                continue
            if not inspect.getdoc(obj):
                missing.append(f"{mod.__name__}.{name}")
            if inspect.isclass(obj):
                for mname, m in vars(obj).items():
                    if mname.startswith("_") or not inspect.isfunction(m):
                        continue
                    if not inspect.getdoc(getattr(obj, mname)):  # a documented base method documents it
                        missing.append(f"{mod.__name__}.{name}.{mname}")
    assert not missing, missing


def test_no_object_typed_fields():
    """No dataclass field typed ``object`` standing in for a real type."""
    bad = []
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                for st in node.body:
                    if isinstance(st, ast.AnnAssign) and "object" in ast.unparse(st.annotation).split(" | "):
                        bad.append(f"{path.relative_to(PACKAGE)}:{st.lineno} {ast.unparse(st)}")
    assert not bad, bad


# --------------------------------------------------------------------------- the catalogue
def test_every_consumer_takes_the_catalogue():
    from designer.codegen.printer import C_FUNCS
    from designer.codegen.python.artefacts import MATH_FUNCTIONS
    from designer.numeric.casadi_bridge import _FUNCS
    from designer.spec.expressions import FUNCTIONS

    assert set(FUNCTIONS) == set(catalogue.BY_NAME)
    for f in catalogue.FUNCTIONS:
        assert f.c in C_FUNCS, f.name
        if f.printed in ("call", "sqrt"):
            assert (f.name, f.numpy) in MATH_FUNCTIONS
        if f.printed != "sqrt":
            assert f.sympy in _FUNCS, f.name


SAFE_ARGUMENT = {"asin": "0.5*sin(x)", "acos": "0.5*sin(x)", "log": "2 + sin(x)", "sqrt": "2 + sin(x)",
                 "atan2": "x, 2 + cos(x)"}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("fn", [f.name for f in catalogue.FUNCTIONS if f.printed in ("call", "sqrt")])
def test_float32_with_every_catalogue_function_verifies(fn, tmp_path, capsys):
    """The bug: a float32 spec with cosh or tan generated, then verify failed with an internal
    error (the error bound had no rule for them).  Now every function of the catalogue has one."""
    arg = SAFE_ARGUMENT.get(fn, "0.1*x")
    f = f"0.1*{fn}({arg})"
    # the operating range |x|, |y| <= 10: f finite in float over it (exp(0.1 x) <= e, tan away from
    # its pole) -- over the default 1e3, (g0) rightly refuses cosh, exp, sinh and tan
    doc = make_spec(**{"name": "f32", "precision": "float32", "plant.f": f, "actuator": {"u_min": -100.0,
                                                                                      "u_max": 100.0},
                       "limits": {"input_max": 10.0}})  # fmt: skip
    spec = tmp_path / "f.toml"
    spec.write_text(to_toml(doc))
    out = tmp_path / "out"
    assert main(["generate", str(spec), "--out", str(out)]) == 0, capsys.readouterr().err
    rc = main(["verify", str(out)])
    text = capsys.readouterr()
    assert rc == 0, text.out + text.err
    assert "internal error" not in text.err


# --------------------------------------------------------------------------- reserved names
@pytest.mark.parametrize("law,name", [("ftsmc", "zi"), ("ftsmc", "zd"), ("pid", "zi"), ("ntsm_ude", "zf0"),
                                      ("ftsmc", "z"), ("cftc", "power"), ("ntsm_ude", "u_eq")])
def test_a_parameter_may_not_take_a_law_name(law, name, write_spec, capsys):
    """The bug: law = "ftsmc" with a plant parameter ``zi`` was accepted, became the same sympy
    symbol as the law's state and generate exited 3.  Now the law's own names are reserved."""
    from designer.laws import LAWS

    ctl = {"law": law, **LAWS[law].to_table(LAWS[law].default_gains())}  # the law writes its own table
    doc = make_spec(**{"controller": ctl, "plant.params": {name: 1.0}, "plant.f": f"-{name}*x"})
    assert main(["generate", str(write_spec(doc)), "--out", str(write_spec(doc).parent / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"plant.params.{name}" in err and "rename" in err


def test_every_reserved_name_is_refused_and_explained(write_spec, capsys):
    from designer.spec.names import reserved

    taken = reserved(("ntsm_ude",))
    for name in list(taken)[:: max(1, len(taken) // 25)]:
        if not name.isidentifier() or not name[0].isalpha():
            continue
        doc = make_spec(**{"plant.params": {name: 1.0}})
        assert main(["check", str(write_spec(doc))]) == 2, name
        assert f"plant.params.{name}" in capsys.readouterr().err


#: the largest cyclomatic complexity a function of the package may have (issue 25, item 5)
MAX_COMPLEXITY = 20


def _blocks(blocks):
    """Every function radon found, the methods of classes and the closures of functions included."""
    for b in blocks:
        yield b
        yield from _blocks(getattr(b, "methods", []) + getattr(b, "closures", []))


def test_no_function_of_the_package_is_more_complex_than_20():
    from radon.complexity import cc_visit

    over = []
    for path in sorted((ROOT / "designer").rglob("*.py")):
        for b in _blocks(cc_visit(path.read_text(encoding="utf-8"))):
            if b.complexity > MAX_COMPLEXITY:
                over.append(f"{path.relative_to(ROOT)}:{b.lineno} {b.name} ({b.complexity})")
    assert not over, "over complexity 20 (radon): " + "; ".join(over)
