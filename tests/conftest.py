"""Shared fixtures: spec builders, tool availability with visible skip reasons."""

from __future__ import annotations

import atexit
import copy
import json
import os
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
