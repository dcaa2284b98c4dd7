"""Shared fixtures: spec builders, tool availability with visible skip reasons."""

from __future__ import annotations

import os

# As the command line runs (designer/cli.py): no BLAS thread pool.  A pool whose threads spin in
# np.dot while the run job forks its figure workers hung a worker of the test run for 25 minutes;
# set before numpy loads (this file is the first the workers import).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import atexit  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
IN_CI = bool(os.environ.get("CI"))

# Every cache of the tool (compiled loops, proofs, template bytecode: designer.util.cc.cache_dir)
# goes to a temporary folder of this test run, set before any designer module runs: a test never
# reads what an earlier run -- or an older version of the code -- left in the user's cache.  The
# controlling process makes the folder; the xdist workers (and every CLI subprocess) inherit it
# through the environment, so they share one cache within the run.
_TEST_CACHE_VAR = "DESIGNER_TEST_CACHE_DIR"
# A developer may keep one across runs by setting DESIGNER_TEST_CACHE_DIR (safe: every key is the
# content it stands for -- the package's bytes and the dependencies' versions for a proof, the C
# source and the compiler's flags for a library); CI and a plain `pytest` start from an empty one.
if not os.environ.get(_TEST_CACHE_VAR):
    os.environ[_TEST_CACHE_VAR] = tempfile.mkdtemp(prefix="designer-test-cache-")
    os.environ["DESIGNER_TEST_CACHE_TEMPORARY"] = "1"  # the workers inherit it
    # the process that made the folder removes it when it exits, after its workers are gone
    atexit.register(shutil.rmtree, os.environ[_TEST_CACHE_VAR], ignore_errors=True)
TEST_CACHE = Path(os.environ[_TEST_CACHE_VAR])
#: True when this run uses the developer's cache (DESIGNER_TEST_CACHE_DIR set before pytest started)
TEST_CACHE_KEPT = not os.environ.get("DESIGNER_TEST_CACHE_TEMPORARY")
os.environ["DESIGNER_CACHE_DIR"] = str(TEST_CACHE)

BASE = {
    "name": "t_ctl",
    "sample_time": 1.0e-4,
    "plant": {"f": "0", "g": "1", "params": {}},
    # the gains of examples/paper_sim.toml: the measured loop holds at (m)'s default perturbations
    # (input gain x0.5 and x2, one sample of delay), so a spec built on BASE generates; rho = 50,
    # T = 0.01 cycles at half the input gain (issue 23: (m) is an error there)
    "controller": {"law": "ntsm_ude", "p": 5, "q": 3, "rho": 150.0, "filter": {"order": 2, "T": 0.02, "k": 2.0}},
    "check": {"duration": 5.0},
}


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON string escapes are valid TOML
    if isinstance(v, float):
        return repr(v) if v == v and v not in (float("inf"), float("-inf")) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def to_toml(doc: dict, prefix="") -> str:
    """A minimal TOML writer for test specs (tables after scalars, nested tables dotted)."""
    lines, tables = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{prefix}{k}"
        out += f"\n[{name}]\n" + to_toml(v, prefix=name + ".")
    return out


def make_spec(**changes) -> dict:
    """BASE with dotted-key changes, e.g. make_spec(**{"controller.rho": 2.0}); None deletes."""
    doc = copy.deepcopy(BASE)
    for dotted, val in changes.items():
        *path, last = dotted.split(".")
        d = doc
        for p in path:
            d = d.setdefault(p, {})
        if val is None:
            d.pop(last, None)
        else:
            d[last] = val
    return doc


@pytest.fixture
def write_spec(tmp_path):
    def _write(doc_or_text, name="spec.toml"):
        p = tmp_path / name
        if isinstance(doc_or_text, (bytes, bytearray)):
            p.write_bytes(doc_or_text)
        else:
            p.write_text(doc_or_text if isinstance(doc_or_text, str) else to_toml(doc_or_text))
        return p

    return _write


def without_table(text: str, table: str) -> str:
    """A spec's ``text`` without its ``[table]`` section (up to the next table that is not one of
    its sub-tables, or the end).  For a test whose point is not that table: the rig without
    ``[uncertainty]`` declares two worlds instead of ten, and its check costs a fifth."""
    lines, out, inside = text.splitlines(keepends=True), [], False
    for line in lines:
        head = line.strip()
        if head.startswith("["):
            name = head.strip("[]").split("]")[0].strip()
            inside = name == table or name.startswith(table + ".")
        if not inside:
            out.append(line)
    assert len(out) < len(lines), f"no [{table}] in the spec"
    return "".join(out)


#: where :func:`example_check_json` keeps each shipped example's cold check (and its cache)
COLD_CHECKS = TEST_CACHE / "cold_checks"
#: the xdist group of the tests that read :func:`example_check_json`: one worker runs them all, so
#: each example's check is measured once per test run and the others read it (pyproject: loadgroup)
EXAMPLE_CHECKS = pytest.mark.xdist_group("example_checks")


def one_worker(fixture: str):
    """The mark of each test that takes the module fixture ``fixture`` (an expensive one): pytest-xdist
    makes a module fixture once in every worker that runs one of its tests, so its tests are one
    xdist group (run on one worker: pyproject's loadgroup) and the fixture is made once per test run."""
    module = sys._getframe(1).f_globals.get("__name__", "")
    return pytest.mark.xdist_group(f"{module}::{fixture}")


def example_check_json(name: str) -> dict:
    """``designer check --json examples/<name>.toml`` run once per test run, in a fresh process on
    an EMPTY cache of its own (every proof derived, every battery measured: what a first-time user
    gets), then kept for the run's other tests (a file lock makes the xdist workers share it).

    The run's check-results entry is copied into the run's shared cache under its own key (the
    spec's bytes, the package's code, the dependencies: :mod:`designer.util.cache`), so a later
    ``designer check``/``generate`` of the same example in this run reads it instead of measuring
    the ten worlds of the rig again."""
    import fcntl

    COLD_CHECKS.mkdir(parents=True, exist_ok=True)
    doc_path = COLD_CHECKS / f"{name}.json"
    with open(COLD_CHECKS / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not doc_path.exists():
            store = COLD_CHECKS / name
            shutil.rmtree(store, ignore_errors=True)
            env = {k: v for k, v in os.environ.items() if k != "DESIGNER_NO_CACHE"}
            env["DESIGNER_CACHE_DIR"] = str(store)
            res = subprocess.run([sys.executable, "-m", "designer.cli", "check", "--json", str(EXAMPLES / f"{name}.toml")],
                                 capture_output=True, text=True, env=env, timeout=1800)  # fmt: skip
            assert res.returncode in (0, 1), res.stderr
            json.loads(res.stdout)  # strict JSON, or the test that asked fails here
            proofs = store / "proofs"
            for entry in proofs.rglob("*.json"):
                dest = TEST_CACHE / "proofs" / entry.relative_to(proofs)
                if not dest.exists():
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(entry, dest)
            tmp = doc_path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(res.stdout)
            os.replace(tmp, doc_path)
    return json.loads(doc_path.read_text())


def example_checks(name: str) -> list:
    """:func:`example_check_json`'s results as :class:`~designer.checks.results.CheckResult` records."""
    from designer.checks.results import CheckResult

    return [CheckResult.from_dict(d) for d in example_check_json(name)["checks"]]


def need_tool(tool: str):
    """Skip with a visible reason when a tool is missing -- except in CI, where it must exist."""
    path = shutil.which(tool)
    if path is None:
        if IN_CI:
            pytest.fail(f"{tool} is required in CI (.ci/run installs it)")
        pytest.skip(f"{tool} not installed (apt-get install it, or run .ci/run)")
    return path


def run_cli(*args, cwd=None, env=None):
    """Run the installed CLI in a subprocess: what a user types."""
    cmd = [sys.executable, "-m", "designer.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    """key -> corpus.Entry, materialised on first use (see tests/corpus.py)."""
    import corpus as _corpus

    root = tmp_path_factory.mktemp("corpus")
    cache = {}

    def get(key):
        if key not in cache:
            cache[key] = _corpus.materialise(key, root)
        return cache[key]

    return get


_SMALLEST_NORMAL = sys.float_info.min


@pytest.fixture(autouse=True)
def _the_process_keeps_ieee_subnormals():
    """Fails the test that leaves this process flushing subnormals to zero (a shared library built
    with -ffast-math sets FTZ/DAZ for the whole process when it is loaded): every later test's
    arithmetic would change, and a bit-exact comparison fail far from its cause."""
    yield
    assert _SMALLEST_NORMAL / 2.0 != 0.0, "this test left the process flushing subnormals to zero (FTZ/DAZ)"
