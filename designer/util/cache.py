"""A disk cache of JSON results keyed by a structure and by everything that computed them.

Used for the symbolic proofs, which depend on a design's structure (law, p/q, filter order, the
plant expressions) but not on its numbers: a second ``designer check`` after a retune reads them
back.  Entries are JSON (never pickles: reading the cache cannot run code) in
``<cache root>/proofs/<namespace>/<digest>.json``, where the cache root is
:func:`designer.util.cc.cache_dir` (``$DESIGNER_CACHE_DIR`` when set, else the user cache
directory; the compiled loops and the templates' bytecode live under the same root).

The digest is the SHA-256 of :func:`entry_key`, which covers

* the namespace and the caller's key (the design's structure);
* :func:`code_version`: the raw bytes of **every** ``.py`` file of the installed ``designer``
  package, by relative path -- not of a list of modules someone has to keep up to date: a proof
  may call into any module (``numeric/error_loop.py``, ``analysis/transfer.py`` ...), and any
  edit to any of them, a comment included, gives new digests;
* :func:`dependency_versions`: the installed versions of the numeric libraries a proof's result
  can depend on (:data:`NUMERIC_DEPENDENCIES`) and the Python implementation and version.

So an entry can never be stale: whatever changed, the lookup misses and the new result is written
beside the old entries (content-addressed names; nothing is overwritten or pruned in place).  A
cache that cannot be read or written is simply not used; ``DESIGNER_NO_CACHE=1`` bypasses it.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from .cc import cache_dir

__all__ = ["NUMERIC_DEPENDENCIES", "PROOFS_DIR", "code_version", "dependency_versions", "entry_key", "entry_path",
           "json_cached", "json_stored", "package_root"]  # fmt: skip

#: the distributions whose versions a cached result depends on: the symbolic engine and its
#: arbitrary-precision arithmetic, the numeric libraries the proofs evaluate with
NUMERIC_DEPENDENCIES = ("sympy", "mpmath", "casadi", "numpy", "scipy", "control")
#: the proofs' folder under the cache root
PROOFS_DIR = "proofs"


def package_root() -> Path:
    """The folder of the ``designer`` package this process imported (a checkout, an installed
    wheel, or a copy on ``PYTHONPATH``)."""
    return Path(__file__).resolve().parent.parent


@lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 over the relative path and raw bytes of every ``.py`` file under
    :func:`package_root` (sorted; ``__pycache__`` holds no ``.py``), computed once per process.

    All of them, not the ones a proof is known to import: what a computation loads is whatever
    its call graph reaches, and hashing the whole package (about 1.3 MB, a few ms) is the simple
    way to be sure none is missed."""
    root = package_root()
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix().encode()
        data = path.read_bytes()
        h.update(b"%d\0%s\0%d\0" % (len(rel), rel, len(data)) + data)  # lengths: no two file sets hash alike
    return h.hexdigest()


def _installed(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=1)
def dependency_versions() -> dict:
    """``{distribution: version}`` of :data:`NUMERIC_DEPENDENCIES` and ``{"python": ...}``
    (implementation, version and build), computed once per process."""
    out = {dist: _installed(dist) for dist in NUMERIC_DEPENDENCIES}
    out["python"] = f"{sys.implementation.name} {platform.python_version()} {sys.version}"
    return out


def entry_key(namespace: str, key: str) -> str:
    """The text an entry's digest is taken of: namespace, key, code and dependencies."""
    return json.dumps({"namespace": namespace, "key": key, "code": code_version(), "deps": dependency_versions()},
                      sort_keys=True)  # fmt: skip


def entry_path(namespace: str, key: str) -> Path:
    """Where the entry of ``(namespace, key)`` lives under the current code and dependencies."""
    digest = hashlib.sha256(entry_key(namespace, key).encode()).hexdigest()
    return cache_dir() / PROOFS_DIR / namespace / f"{digest}.json"


def json_stored(namespace: str, key: str):
    """The value :func:`json_cached` holds for this key under this code and these dependencies,
    or None when there is none (nothing is computed; ``DESIGNER_NO_CACHE=1``: None)."""
    if os.environ.get("DESIGNER_NO_CACHE"):
        return None
    try:
        return json.loads(entry_path(namespace, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def json_cached(namespace: str, key: str, compute):
    """``compute()``'s JSON-serialisable result, from the cache when this key, this code and
    these dependencies have computed it before (:func:`entry_key`).  ``DESIGNER_NO_CACHE=1``
    bypasses the cache."""
    if os.environ.get("DESIGNER_NO_CACHE"):
        return compute()
    path = entry_path(namespace, key)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        pass
    value = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(value), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        pass
    return value
