"""The proof cache cannot be stale: its key covers every module of the package, the numeric
dependencies' versions and Python's; a miss writes beside the old entries; a warm cache gives the
verdicts of an empty one."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from designer.util import cache

from conftest import COLD_CHECKS, EXAMPLE_CHECKS, EXAMPLES, ROOT, example_check_json, without_table

PACKAGE = ROOT / "designer"


def _copy_checkout(dest: Path) -> Path:
    """The package and its templates, laid out as in a checkout (templates/ beside designer/)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(PACKAGE, dest / "designer", ignore=ignore)
    shutil.copytree(ROOT / "templates", dest / "templates", ignore=ignore)
    return dest


def _env(pythonpath: Path | None, cache_dir: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DESIGNER_NO_CACHE", "PYTHONPATH")}
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    env["DESIGNER_CACHE_DIR"] = str(cache_dir)
    return env


def _check_json(spec: Path, env: dict, cwd: Path) -> dict:
    res = subprocess.run([sys.executable, "-m", "designer.cli", "check", "--json", str(spec)], capture_output=True,
                         text=True, env=env, cwd=cwd, timeout=900)  # fmt: skip
    assert res.returncode in (0, 1), res.stderr
    return json.loads(res.stdout)


def _entries(cache_dir: Path) -> dict:
    """``{relative path: (inode, mtime_ns)}`` of every proof entry: a hit rewrites none of them."""
    root = cache_dir / cache.PROOFS_DIR
    return {p.relative_to(root).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns) for p in sorted(root.rglob("*.json"))}


def _independent_code_hash(root: Path) -> str:
    """A second derivation of "the package's modules changed": every .py file's path and bytes."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\n" + hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


@pytest.mark.slow  # a copy of the package and four runs of its checks in fresh processes (~20 s)
def test_an_edit_to_any_module_a_proof_calls_is_a_miss(tmp_path):
    """In a copy of the package run through the CLI: empty cache -> entries written; again -> the
    same entries read (none rewritten); a comment appended to numeric/error_loop.py, then to
    analysis/transfer.py (modules the proofs call that the old hand-written list left out) ->
    new entries beside the old ones."""
    work = _copy_checkout(tmp_path / "checkout")
    store = tmp_path / "cache"
    env = _env(work, store)
    where = subprocess.run([sys.executable, "-c", "import designer; print(designer.__file__)"], env=env, cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    assert Path(where).resolve() == (work / "designer" / "__init__.py").resolve()
    # the paper example on its nominal world only: the proofs are the point, not its eight corners
    spec = tmp_path / "paper_sim.toml"
    spec.write_text(without_table((EXAMPLES / "paper_sim.toml").read_text(), "uncertainty"))

    first = _check_json(spec, env, tmp_path)
    cold = _entries(store)
    assert len(cold) >= 2, cold  # the common proofs and the law's (namespaces "common" and "ntsm_ude")
    assert {k.split("/")[0] for k in cold} >= {"common", "ntsm_ude"}

    again = _check_json(spec, env, tmp_path)
    assert _entries(store) == cold  # a hit: no entry written, none rewritten
    assert [(c["id"], c["status"], c["message"]) for c in again["checks"]] == \
           [(c["id"], c["status"], c["message"]) for c in first["checks"]]

    seen = cold
    for module in ("numeric/error_loop.py", "analysis/transfer.py"):
        path = work / "designer" / module
        path.write_bytes(path.read_bytes() + b"\n# an edit the proofs' results do not depend on\n")
        _check_json(spec, env, tmp_path)
        now = _entries(store)
        assert set(seen) < set(now), module  # the old entries stay, untouched ...
        assert {k: now[k] for k in seen} == seen
        assert len(now) == len(seen) + len(cold), module  # ... and each namespace got a new one
        seen = now


def test_code_version_covers_every_module(tmp_path, monkeypatch):
    """Any .py file of the package, one no proof imports included, and a new file, change the
    code version exactly when an independent hash of the modules changes; a non-.py file does
    not (it is no module)."""
    copy = tmp_path / "designer"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "package_root", lambda: copy)
    versions = []

    def record():
        cache.code_version.cache_clear()
        versions.append((cache.code_version(), _independent_code_hash(copy)))

    try:
        record()
        (copy / "notes.txt").write_text("not a module")
        record()
        for rel in ("cli.py", "sweep/figures.py", "__init__.py"):
            (copy / rel).write_bytes((copy / rel).read_bytes() + b"#")
            record()
        (copy / "numeric" / "new_module.py").write_text("X = 1\n")
        record()
        changed = [a[0] != b[0] for a, b in itertools.pairwise(versions)]
        assert changed == [False, True, True, True, True]
        assert changed == [a[1] != b[1] for a, b in itertools.pairwise(versions)]
    finally:
        cache.code_version.cache_clear()


def test_the_key_changes_with_a_dependency_or_python(monkeypatch):
    cache.dependency_versions.cache_clear()
    try:
        base = cache.entry_path("ntsm_ude", "structure")
        assert base.parent == cache.cache_dir() / cache.PROOFS_DIR / "ntsm_ude"
        assert cache.entry_path("ntsm_ude", "structure") == base  # deterministic
        assert cache.entry_path("ntsm_ude", "other structure") != base
        assert cache.entry_path("common", "structure").name != base.name
        real = cache.metadata.version
        for dist in cache.NUMERIC_DEPENDENCIES:
            monkeypatch.setattr(cache.metadata, "version", lambda d, _dist=dist: "0.0.0-other" if d == _dist else real(d))
            cache.dependency_versions.cache_clear()
            assert cache.dependency_versions()[dist] == "0.0.0-other"
            assert cache.entry_path("ntsm_ude", "structure") != base, dist
            monkeypatch.setattr(cache.metadata, "version", real)
        cache.dependency_versions.cache_clear()
        assert cache.entry_path("ntsm_ude", "structure") == base
        monkeypatch.setattr(cache.platform, "python_version", lambda: "3.99.0")
        cache.dependency_versions.cache_clear()
        assert cache.entry_path("ntsm_ude", "structure") != base
    finally:
        monkeypatch.undo()
        cache.dependency_versions.cache_clear()


def test_designer_cache_dir_moves_the_proofs(tmp_path, monkeypatch):
    monkeypatch.setenv("DESIGNER_CACHE_DIR", str(tmp_path / "elsewhere"))
    monkeypatch.delenv("DESIGNER_NO_CACHE", raising=False)
    calls = []
    value = cache.json_cached("test_ns", "k", lambda: calls.append(1) or {"v": [1, 2]})
    assert value == {"v": [1, 2]} and calls == [1]
    assert cache.json_cached("test_ns", "k", lambda: calls.append(1) or {"v": "recomputed"}) == {"v": [1, 2]}
    assert calls == [1]
    files = list((tmp_path / "elsewhere" / cache.PROOFS_DIR / "test_ns").glob("*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text()) == {"v": [1, 2]}


def test_the_tests_use_a_temporary_cache():
    from conftest import TEST_CACHE, TEST_CACHE_KEPT

    assert Path(os.environ["DESIGNER_CACHE_DIR"]) == TEST_CACHE
    assert cache.cache_dir() == TEST_CACHE
    if TEST_CACHE_KEPT:
        pytest.skip("DESIGNER_TEST_CACHE_DIR is set: this run uses the developer's cache on purpose")
    assert Path(TEST_CACHE).resolve().is_relative_to(Path(__import__("tempfile").gettempdir()).resolve())


def _verdicts(doc) -> list:
    return [(c["id"], c["severity"], c["status"], c["message"]) for c in doc["checks"]]


@EXAMPLE_CHECKS
@pytest.mark.slow
def test_empty_and_warm_cache_give_the_same_verdicts():
    """``designer check --json`` of every example, the rig included: on an empty cache
    (:func:`conftest.example_check_json`, a fresh process with a cache of its own) and again on the
    cache that run left behind (read, not recomputed: no entry is written or rewritten) -- the same
    ids, severities, statuses and messages."""
    specs = sorted(EXAMPLES.glob("*.toml"))
    assert len(specs) >= 6
    for spec in specs:
        cold = example_check_json(spec.stem)
        store = COLD_CHECKS / spec.stem
        written = _entries(store)
        assert written, spec.stem
        # cwd: not the checkout (python -m puts the cwd first on sys.path)
        warm = _check_json(spec, _env(None, store), store)
        assert _entries(store) == written, spec.stem  # every proof and result came from the cache
        assert _verdicts(warm) == _verdicts(cold), spec.stem
